"""The calibration's touches: guarded UR5 touches spread over the object's top band and its top.

Wiring only. The object's region comes through the table-plane extrinsic (``calibration.
table_plane``), a few millimetres from where the UR5 will feel it, not the configured one, which
can put it centimetres off: touches planned through that missed (the lost first version landed
9-50 % of them). The object is clamped, so nothing may press it but the pads: side touches run
only in a band just under its top (``SIDE_BAND_M``: the gripper housing, as wide as the closed
fingers, stays above the object), top touches (the XELA tip pad) only where the camera saw the
top. Each touch is ``explore_actions.execute_touch`` (SafeArm, ``controller.touch``) after a
transit above the object.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from calibration.plan import spread, surface_points, touch_features
from controller.phases.explore_actions import TouchRefused, execute_touch
from core.errors import SafetyStop
from core.transforms import invert, make_T
from perception.occupancy import OccupancyGrid
from planning.touches import first_meetings, pad_specs, touch_candidates

TRANSIT_CLEARANCE_M = 0.05  # fingertips travel between touches this far above the object's region
SIDE_BAND_M = 0.028  # side touches within this of the object's top (pad centre to finger root ~3 cm)
TOP_SEEN_M = 0.006  # a top touch starts above a point the camera saw on the top, this close in xy
TOP_LAYER_M = 0.015  # points this close to the highest are the top
# The XELA pads only: the Contactile 3 x 3 pad covers a third of its finger's face, and on a clamped
# object the rest of that face met it unfelt until the UR5 protective-stopped (50 N, 6.7 mm deep).
TOUCH_SENSORS = ("xela",)
# A side pad's centre this far under the seen top at least: the top edge then meets the pad, where
# above it the edge met the bare face under the pad (50 N, a protective stop on the clamped box).
SIDE_UNDER_TOP_M = 0.004
SOLID_PITCH_M = 0.002  # the seen top carried down as points this far apart (m)
# The bare face may meet the object this much before the pad (m): an edge on the clamped object
# reads ~16 N per mm (50 N at 3.1 mm), and the pad feels the first tenth of a newton.
BARE_LEAD_M = 0.001
SEEN_OFF_M = 0.003  # how far the seen outline may be off across a line (edge pixels, the extrinsic)
PRESS_M = 0.0001  # past the first contact: a whole finger face on a clamped flat wall reads ~130 N per mm


@dataclass
class Touching:
    """What the touches gave: surface points (world, m) and their bookkeeping."""

    points: list = field(default_factory=list)  # (K,3) arrays, one per contacted touch
    tried: int = 0
    contacted: int = 0
    refused: int = 0

    @property
    def cloud(self) -> np.ndarray:
        return np.vstack(self.points) if self.points else np.zeros((0, 3))


def touch_object(dev, cfg, found, budget: int, opening_m: float, *, action=None, progress=None) -> Touching:
    """Up to ``budget`` touches on the object in ``found`` (``views.ObjectRegion``)."""
    out = Touching()
    candidates, meets = plan_touches(dev, found, opening_m, cfg.touch_grid_m)
    lo, hi = found.lo, found.hi
    ex = dev.config.exploration
    grid = OccupancyGrid(lo, hi, ex.voxel_m, clamp=ex.log_odds_clamp, prior=ex.prior_occupancy)  # nothing known free
    order = spread(touch_features(candidates, meets, found.centre, float(np.max(hi - lo))), len(candidates))
    for i in order:
        if out.tried >= budget:
            break
        touch = candidates[i]
        if action is not None:
            action("touch", kind=touch.kind, pad=f"{touch.sensor}/{touch.pad}")
        try:
            transit(dev, touch.q_above, hi[2] + TRANSIT_CLEARANCE_M)
            outcome = execute_touch(dev, touch, grid, opening_m, press_m=PRESS_M, speed_m_s=cfg.touch_speed_m_s,
                                    clear_m=meets[i] - cfg.touch_approach_m)
        except TouchRefused:
            out.refused += 1  # the way there was refused before the arm moved: not a touch
            continue
        except SafetyStop:
            if not dev.ur5.safety_state().can_move:
                raise  # a real stop: the supervisor handles it
            out.refused += 1  # a command refused before it moved the arm: the next transit lifts from here
            continue
        out.tried += 1
        if outcome.contacted:
            out.contacted += 1
            for c in outcome.contacts:
                out.points.append(surface_points(c.points, c.normals, c.forces_n, cfg.contact_stiffness_n_per_m))
        if progress is not None:
            progress("touch", out.tried, budget, f"{out.contacted} contacted, {len(out.cloud)} points")
    if len(candidates):
        transit(dev, None, hi[2] + TRANSIT_CLEARANCE_M)
    return out


def plan_touches(dev, found, opening_m: float, grid_m: float) -> tuple[list, list[float]]:
    """Side touches in the band under the top and top touches above seen top points, reachable and clear,
    whose pad meets the seen object first; with the travel (m) at which it is predicted to."""
    ex = dev.config.exploration
    top_z = float(np.percentile(found.object_world[:, 2], 99)) if len(found.object_world) else found.hi[2]
    pads = pad_specs(dev.config.gripper, dev.config.tactile, opening_m, ex.voxel_m)

    def candidates(lo, hi):
        return touch_candidates(lo, hi, pads, gripper=dev.config.gripper, opening_m=opening_m, model=dev.ur5.model,
                                T_world_base=dev.T_world_ur5_base, T_tool0_gripper=dev.T_tool0_gripper,
                                q_seed=dev.ur5.joint_state().q, obstacle_points=found.obstacles_world,
                                clearance_m=ex.touch_clearance_m, grid_m=grid_m,
                                standoff_m=ex.touch_standoff_m, envelope=dev.ur5.envelope)

    band_lo = np.array([found.lo[0], found.lo[1], top_z - SIDE_BAND_M])
    side = [c for c in candidates(band_lo, found.hi)
            if c.kind == "side" and c.start[2] <= top_z - SIDE_UNDER_TOP_M]
    top_points = found.object_world[found.object_world[:, 2] > top_z - TOP_LAYER_M]
    top = []
    if len(top_points):
        seen = cKDTree(top_points[:, :2])
        top = [c for c in candidates(found.lo, found.hi)
               if c.kind == "top" and seen.query(c.start[:2])[0] <= TOP_SEEN_M]
    solid = seen_solid(found.object_world, top_points, top_z - SIDE_BAND_M - SOLID_PITCH_M)
    kept, meets = [], []
    for c in side + top:
        if c.sensor not in TOUCH_SENSORS:
            continue
        meet = pad_meets_first(c, solid, ex.voxel_m)
        if meet is not None:
            kept.append(c)
            meets.append(meet)
    return kept, meets


def seen_solid(object_world: np.ndarray, top_points: np.ndarray, floor_z: float) -> np.ndarray:
    """(N,3) the object as the camera saw it, as a solid: its points, and its top carried straight down
    to ``floor_z`` (world m; the walls under a seen top edge, which a view from above barely sees)."""
    if not len(top_points):
        return object_world
    cells = np.unique(np.round(top_points[:, :2] / SOLID_PITCH_M), axis=0) * SOLID_PITCH_M
    levels = np.arange(floor_z, float(top_points[:, 2].max()), SOLID_PITCH_M)
    walls = np.column_stack([np.repeat(cells, len(levels), axis=0), np.tile(levels, len(cells))])
    return np.vstack([object_world, walls])


def pad_meets_first(touch, solid: np.ndarray, pitch_m: float) -> float | None:
    """Where (travel, m) the touch first meets the seen solid when its pad meets it and the bare face
    does not meet it more than ``BARE_LEAD_M`` first, with the solid where it was seen and
    ``SEEN_OFF_M`` off to every side across the line; None otherwise. On a clamped object a bare
    part's contact is felt only by the arm's protective stop: a diagonal line's box corner that
    lands on the finger's edge beside the pad, a top edge under the pad."""
    m = SEEN_OFF_M
    first = np.inf
    for shift in ((0.0, 0.0), (m, 0.0), (-m, 0.0), (0.0, m), (0.0, -m)):
        pad, bare = first_meetings(touch, solid, pitch_m, shift_m=shift)
        if not (np.isfinite(pad) and bare >= pad - BARE_LEAD_M):
            return None
        first = min(first, pad, bare)
    return float(first)


def transit(dev, q_above, clear_z_m: float) -> None:
    """Fingertips up to ``clear_z_m`` (world z) along a line, across at that height along a line, then
    straight down to ``q_above`` (only up when ``q_above`` is None).

    The calibration object is clamped: a joint-space move from one touch to the next could sweep a
    finger or the housing through it (a protective stop), where the exploration's light targets slide.
    """
    grip = dev.config.gripper
    reach = float(np.linalg.norm(dev.T_tool0_gripper[:3, 3])) + grip.finger_root_z_m + grip.finger.length
    height_m = clear_z_m + reach  # tool0 height that keeps hanging fingertips above clear_z_m
    T_base_world = invert(dev.T_world_ur5_base)
    T_now = dev.T_world_ur5_base @ dev.ur5.model.fk(dev.ur5.joint_state().q)
    if T_now[2, 3] < height_m:
        dev.ur5.move_pose(T_base_world @ make_T(T_now[:3, :3], [*T_now[:2, 3], height_m]), linear=True)
    if q_above is None:
        return
    T_goal = dev.T_world_ur5_base @ dev.ur5.model.fk(q_above)
    dev.ur5.move_pose(T_base_world @ make_T(T_goal[:3, :3], [*T_goal[:2, 3], max(height_m, T_goal[2, 3])]), linear=True)
    dev.ur5.move_pose(T_base_world @ T_goal, linear=True)
