"""Scripted demonstrations in the seed's style: who moves where, frame by frame.

A :class:`DemoScript` holds the tool (the object whose log is kept), the hand, the other
objects and their world poses per frame, the camera pose and, for the ground truth, the
interaction type each other object declares (balls are *in* the mug, the struck block is
*under* the hammer ...). Objects not yet in the scene are parked under the table.
Every number that varies (sizes, yaw, camera, timing offsets) comes from the caller's
generator, so a seed gives one dataset.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from core.transforms import look_at, make_T
from perception.tactile_log.types import GRASPED, IN, ON, UNDER
from sim_fakes.demos.hand import make_hand
from sim_fakes.demos.tools import TRAY_FLOOR, make_ball, make_block, make_tool
from sim_fakes.world.shapes import ShapeInstance

PARKED = make_T(t=[0.0, 0.0, -5.0])  # under the table: never seen, never near
FPS = 10.0


@dataclass
class Actor:
    """One moving or resting thing of a demonstration."""

    name: str
    shape: ShapeInstance
    relation: int | None        # ground-truth type it gives the tool's points (None: the tool)
    colour: tuple
    poses: np.ndarray           # (T,4,4) T_world_actor per frame


@dataclass
class DemoScript:
    name: str
    actors: list                # the tool first, then the hand, then the others
    T_world_camera: np.ndarray
    hand_keypoints: np.ndarray  # (21,3) in the hand frame
    fps: float = FPS

    @property
    def tool(self) -> Actor:
        return self.actors[0]

    @property
    def frames(self) -> int:
        return len(self.tool.poses)


def rot(axis: str, angle: float) -> np.ndarray:
    return Rotation.from_euler(axis, angle).as_matrix()


def track(keys: list, n: int) -> np.ndarray:
    """(n,4,4) poses through keyframes ``[(frame, T), ...]``: smoothstep in position, slerp in rotation,
    constant before the first and after the last key."""
    frames = np.array([k for k, _ in keys], float)
    out = np.empty((n, 4, 4))
    for i in range(n):
        j = int(np.clip(np.searchsorted(frames, i, side="right") - 1, 0, len(keys) - 1))
        if j == len(keys) - 1 or i <= frames[0]:
            out[i] = keys[j][1] if i > frames[0] else keys[0][1]
            continue
        (f0, T0), (f1, T1) = keys[j], keys[j + 1]
        s = (i - f0) / (f1 - f0)
        s = s * s * (3 - 2 * s)
        slerp = Slerp([0, 1], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
        out[i] = make_T(slerp([s]).as_matrix()[0], (1 - s) * T0[:3, 3] + s * T1[:3, 3])
    return out


def attached(poses: np.ndarray, T_parent_child: np.ndarray, present=None) -> np.ndarray:
    """Poses of a child rigidly held by a parent (parked where ``present`` is False)."""
    out = poses @ T_parent_child
    if present is not None:
        out[~np.asarray(present)] = PARKED
    return out


def camera_pose(rng: np.random.Generator, target) -> np.ndarray:
    """A static camera 0.5-0.6 m from the scene, 50-62 deg above the table, on the -y side."""
    d, el = rng.uniform(0.5, 0.6), np.radians(rng.uniform(50, 62))
    az = np.radians(-90 + rng.uniform(-25, 25))
    eye = np.asarray(target, float) + d * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return look_at(eye, target)


SKIN, WOOD, STEEL, CERAMIC, RED, GREEN = (0.85, 0.65, 0.5), (0.6, 0.4, 0.2), (0.6, 0.62, 0.65), \
    (0.9, 0.9, 0.85), (0.8, 0.15, 0.1), (0.2, 0.6, 0.25)


def mug_pour(rng, n: int) -> DemoScript:
    """A hand grasps the mug's handle, then three balls drop into the mug."""
    mug = make_tool("mug", rng)
    p = mug.params
    T_mug = make_T(rot("z", -0.5 + rng.uniform(-0.3, 0.3)), [rng.uniform(-0.02, 0.02), 0, 0])
    r_bottom = p["bottom_ratio"] * p["top_radius"]
    z_c = p["handle_center_ratio"] * p["height"]
    x_wall = r_bottom + (p["top_radius"] - r_bottom) * z_c / p["height"] - p["wall"] / 2
    hand, kp = make_hand(p["handle_radius"], depth=p["handle_radius"] + 0.012)
    R_hand = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])  # approach -x, fingers spread up
    grasp = make_T(R_hand, [x_wall + p["handle_reach"], 0, z_c])
    k = int(rng.integers(6, 9))
    hand_poses = track([(0, make_T(t=[0.12, 0, 0.03]) @ grasp), (k, grasp)], n)
    actors = [Actor("mug", mug, None, CERAMIC, np.repeat(T_mug[None], n, 0)),
              Actor("hand", hand, GRASPED, SKIN, T_mug @ hand_poses)]
    r_in = r_bottom - p["wall"]
    for i in range(3):
        radius = 0.013
        a = 2 * np.pi * i / 3 + rng.uniform(-0.3, 0.3)
        rest = make_T(t=[(r_in - radius - 0.004) * np.cos(a), (r_in - radius - 0.004) * np.sin(a),
                         p["floor"] + 0.0015])
        start, land = k + 2 + 4 * i, k + 6 + 4 * i
        poses = track([(start, make_T(t=[0, 0, p["height"] + 0.1]) @ rest), (land, rest)], n)
        poses[:start] = np.linalg.inv(T_mug) @ PARKED
        actors.append(Actor(f"ball{i}", make_ball(radius), IN, RED, T_mug @ poses))
    return DemoScript("mug_pour", actors, camera_pose(rng, T_mug[:3, 3] + [0, 0, 0.05]), kp)


def hammer_strike(rng, n: int) -> DemoScript:
    """A hand swings the hammer down onto a block twice."""
    hammer = make_tool("hammer", rng)
    p = hammer.params
    block_size = (rng.uniform(0.06, 0.08), rng.uniform(0.06, 0.08), rng.uniform(0.04, 0.06))
    block = make_block(block_size)
    yaw = rng.uniform(-0.3, 0.3)
    top = block_size[2]
    x_grip = p["head_side"] / 2 + 0.8 * p["handle_length"]
    hand, kp = make_hand(0.010, depth=0.024)
    R_hand = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # from +y, fingers over the handle
    T_hammer_hand = make_T(R_hand, [x_grip, 0, 0.75 * p["head_length"]])

    def swing(lift, pitch):  # head lifted and tilted about the grip (the wrist)
        T = make_T(rot("z", yaw), [0, 0, top + lift])
        pivot = T @ T_hammer_hand
        return pivot @ make_T(rot("y", pitch)) @ np.linalg.inv(T_hammer_hand)

    a = int(rng.integers(6, 8))
    keys = [(0, swing(0.10, 0.25)), (a, swing(0.001, 0.0)), (a + 3, swing(0.001, 0.0)),
            (a + 9, swing(0.07, 0.2)), (a + 15, swing(0.001, 0.0))]
    poses = track(keys, n)
    actors = [Actor("hammer", hammer, None, STEEL, poses),
              Actor("hand", hand, GRASPED, SKIN, attached(poses, T_hammer_hand)),
              Actor("block", block, UNDER, WOOD, np.repeat(make_T(rot("z", yaw))[None], n, 0))]
    return DemoScript("hammer_strike", actors, camera_pose(rng, [0.1, 0, 0.08]), kp)


def _bowl_onto_tray(rng, n: int, logged: str) -> DemoScript:
    """A hand holding the bowl by its rim sets it down on the tray, lets go and leaves."""
    bowl, tray = make_tool("bowl", rng), make_tool("tray", rng)
    p = bowl.params
    T_tray = make_T(rot("z", rng.uniform(-0.3, 0.3)))
    # the hand holds the rim on the side away from the camera (+y), so its forearm leans away
    rest = make_T(rot("z", np.pi / 2 + rng.uniform(-0.4, 0.4)), [rng.uniform(-0.03, 0.03), 0, TRAY_FLOOR])
    start = make_T(rot("x", rng.uniform(-0.15, 0.15)), [-0.06, 0.10, 0.12]) @ make_T(rest[:3, :3])
    hand, kp = make_hand(0.003, depth=0.022)
    R_hand = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]]) @ rot("x", 0.5)  # from above, leaning out
    T_bowl_hand = make_T(R_hand, [p["top_radius"] - 0.002, 0, p["height"] - 0.008])
    k = int(rng.integers(11, 14))
    bowl_poses = track([(0, start), (k, rest)], n)
    hold = bowl_poses @ T_bowl_hand
    leave = track([(k + 3, hold[k]), (k + 9, make_T(t=[0.1, 0.1, 0.15]) @ hold[k])], n)
    hand_poses = np.where(np.arange(n)[:, None, None] <= k + 3, hold, leave)
    tray_a = Actor("tray", tray, UNDER, WOOD, np.repeat(T_tray[None], n, 0))
    bowl_a = Actor("bowl", bowl, ON, CERAMIC, bowl_poses)
    tool, other = (bowl_a, tray_a) if logged == "bowl" else (tray_a, bowl_a)
    tool.relation = None
    name = "bowl_on_tray" if logged == "bowl" else "tray_receives_bowl"
    return DemoScript(name, [tool, Actor("hand", hand, GRASPED, SKIN, hand_poses), other],
                      camera_pose(rng, [0, 0.02, 0.04]), kp)


def bowl_on_tray(rng, n: int) -> DemoScript:
    return _bowl_onto_tray(rng, n, "bowl")


def tray_receives_bowl(rng, n: int) -> DemoScript:
    return _bowl_onto_tray(rng, n, "tray")


def dish_serve(rng, n: int) -> DemoScript:
    """A hand brings a cube (the food) onto the dish, lets go and leaves."""
    dish = make_tool("dish", rng)
    side = rng.uniform(0.04, 0.05)
    cube = make_block((side, side, side))
    T_dish = make_T(rot("z", rng.uniform(-np.pi, np.pi)))
    rest = make_T(rot("z", rng.uniform(-0.5, 0.5)), [rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), 0.0052])
    start = make_T(rot("z", rng.uniform(-0.3, 0.3)), [0.06, 0.12, 0.14]) @ make_T(rest[:3, :3])
    hand, kp = make_hand(side / 2, depth=0.010)
    R_hand = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]) @ rot("x", 0.5)  # forearm leans to +y
    T_cube_hand = make_T(R_hand, [0, 0, side / 2 + 0.005])
    k = int(rng.integers(11, 14))
    cube_poses = track([(0, start), (k, rest)], n)
    hold = cube_poses @ T_cube_hand
    leave = track([(k + 3, hold[k]), (k + 9, make_T(t=[0.05, 0.15, 0.15]) @ hold[k])], n)
    hand_poses = np.where(np.arange(n)[:, None, None] <= k + 3, hold, leave)
    actors = [Actor("dish", dish, None, CERAMIC, np.repeat(T_dish[None], n, 0)),
              Actor("hand", hand, GRASPED, SKIN, hand_poses),
              Actor("cube", cube, ON, GREEN, cube_poses)]
    return DemoScript("dish_serve", actors, camera_pose(rng, [0, 0.02, 0.03]), kp)


def spoon_carry(rng, n: int) -> DemoScript:
    """A hand carries a ball in the spoon across the table, tilting it a little."""
    spoon = make_tool("spoon", rng)
    radius = 0.014
    ball = make_ball(radius)
    tilt = np.radians(20.0)
    L = spoon.params["handle_length"]
    along = np.array([np.cos(tilt), 0, np.sin(tilt)])
    grip = np.array([1.25 * spoon.params["bowl_radius"] - 0.006, 0, 0.013]) + 0.8 * L * along
    normal = np.array([-np.sin(tilt), 0, np.cos(tilt)])
    hand, kp = make_hand(0.008, depth=0.012)
    R_hand = np.column_stack([np.cross([0, 1.0, 0], -normal), [0, 1.0, 0], -normal])
    T_spoon_hand = make_T(R_hand, grip)
    yaw = rng.uniform(-0.4, 0.4)
    keys = [(0, make_T(rot("z", yaw), [-0.12, 0.0, 0.08])),
            (n // 2, make_T(rot("z", yaw + 0.2) @ rot("x", 0.12), [0.0, 0.03, 0.10])),
            (n - 1, make_T(rot("z", yaw + 0.35) @ rot("x", -0.08), [0.08, 0.0, 0.07]))]
    poses = track(keys, n)
    actors = [Actor("spoon", spoon, None, STEEL, poses),
              Actor("hand", hand, GRASPED, SKIN, attached(poses, T_spoon_hand)),
              Actor("ball", ball, IN, RED, attached(poses, make_T(t=[0, 0, 0.003 + 0.0005])))]
    return DemoScript("spoon_carry", actors, camera_pose(rng, [0, 0.0, 0.09]), kp)


DEMOS = {f.__name__: f for f in (mug_pour, hammer_strike, bowl_on_tray, tray_receives_bowl, dish_serve,
                                 spoon_carry)}
