"""`cell sim snapshot`: build a scene, take one Panda view and one UR5 touch on
the target, and write what the cell saw and felt next to the ground truth.

The snapshot directory is written to a temporary sibling and renamed into
place, so a crash never leaves half a snapshot behind.
"""

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from config.hand_geometry import T_gripper_finger, finger_box
from config.loader import load_config, shipped_path
from controller import assembly, snapshot_files
from controller.safety import SafeArm
from controller.touch import guarded_touch, stale_after_s
from core.errors import CellError, SceneError
from core.transforms import apply, invert, look_at, make_T
from drivers.camera import open_camera
from perception.cloud import depth_to_cloud
from perception.tactile.contacts import Contacts, world_contacts
from sim_fakes.world import SimCell

VIEW_RADIUS_M = 0.55  # hemisphere radius around the target (DESIGN.md)
VIEW_ELEVATIONS_DEG = (55.0, 65.0, 45.0, 75.0)
VIEW_AZIMUTH_OFFSETS_DEG = (0.0, 20.0, -20.0, 40.0, -40.0)
TOUCH_SPEED_M_S = 0.03  # slow enough that a 500 Hz check stops within 0.06 mm of contact
TOUCH_STANDOFF_M = 0.02  # guarded travel starts this far outside the target's bounding circle
TOUCH_RISE_M = 0.12  # the tool arrives above the start point and descends, clear of clutter
TOUCH_HEIGHT_FRACTIONS = (0.5, 0.35, 0.65)
TOUCH_AZIMUTH_OFFSETS_DEG = (0, 20, -20, 40, -40, 60, -60, 90, -90)
TOUCH_SENSOR = "xela"  # its outer pad (6x4) does the touch
PATH_SAMPLES = 12


@dataclass
class Snapshot:
    """Everything a snapshot measured, ready to be written."""

    cell: SimCell
    T_world_camera: np.ndarray
    frame: object
    truth: object
    cloud_world: np.ndarray
    cloud_colours: np.ndarray
    contacts: list[Contacts] = field(default_factory=list)
    touch: dict = field(default_factory=dict)


@dataclass
class SnapshotReport:
    out_dir: Path
    seed: int
    target: str
    cloud_points: int
    contacts: int
    contact_error_mm: float

    def summary(self) -> str:
        return (f"snapshot seed {self.seed} -> {self.out_dir}: target {self.target}, {self.cloud_points} cloud points, "
                f"{self.contacts} contacts (mean distance to the true surface {self.contact_error_mm:.2f} mm)")


def _target_centre(cell: SimCell) -> np.ndarray:
    lo, hi = cell.world.target.world_bounds()
    return 0.5 * (lo + hi)


def take_view(cell: SimCell, panda: SafeArm) -> np.ndarray:
    """Move the Panda so its camera looks at the target from the hemisphere; return T_world_camera."""
    centre = _target_centre(cell)
    towards_panda = cell.T_world_panda_base[:2, 3] - centre[:2]
    base_azimuth = np.arctan2(towards_panda[1], towards_panda[0])
    T_base_world = invert(cell.T_world_panda_base)
    for elevation in np.radians(VIEW_ELEVATIONS_DEG):
        for offset in np.radians(VIEW_AZIMUTH_OFFSETS_DEG):
            az = base_azimuth + offset
            eye = centre + VIEW_RADIUS_M * np.array([np.cos(elevation) * np.cos(az),
                                                     np.cos(elevation) * np.sin(az), np.sin(elevation)])
            T_world_camera = look_at(eye, centre)
            T_base_flange = T_base_world @ T_world_camera @ invert(cell.T_flange_camera)
            if panda.model.ik(T_base_flange, q_seed=panda.joint_state().q).success:
                panda.move_pose(T_base_flange)
                return cell.T_world_camera()
    raise CellError("no camera view on the hemisphere around the target is reachable by the Panda; "
                    "check geometry.T_world_panda_base")


def _touch_gripper_pose(pad_centre: np.ndarray, direction: np.ndarray, cell: SimCell) -> np.ndarray:
    """T_world_gripper that puts the XELA outer pad's centre at ``pad_centre``, facing ``direction``.

    The fingers hang down (gripper z = world -z) and the left finger's outer
    face (gripper +y) points along the horizontal approach direction.
    """
    z = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([np.cross(direction, z), direction, z])
    g = cell.config.gripper
    pad_in_gripper = np.array([0.0, cell.gripper.width_m / 2 + g.finger.thickness, g.finger_root_z_m + g.finger.length / 2])
    return make_T(R, pad_centre - R @ pad_in_gripper)


def _path_clear(cell: SimCell, T_world_gripper_path: list[np.ndarray]) -> bool:
    """Finger bodies stay clear of every object but the target along the path."""
    half, centre = finger_box(cell.config.gripper)
    corners = centre + half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 0, 1)])
    others = [o for o in cell.world.objects if o.role != "target"]
    for T_wg in T_world_gripper_path:
        for finger in ("left", "right"):
            pts = apply(T_wg @ T_gripper_finger(cell.config.gripper, finger, cell.gripper.width_m), corners)
            if any(o.signed_distance(pts).min() < 0.003 for o in others):
                return False
    return True


def plan_touch(cell: SimCell):
    """Choose a collision-free, reachable horizontal approach to the target's side."""
    target = cell.world.target
    lo, hi = target.world_bounds()
    axis = target.T_world_object[:3, 3]
    radius = 0.5 * np.hypot(hi[0] - lo[0], hi[1] - lo[1])
    towards_ur5 = cell.T_world_ur5_base[:2, 3] - axis[:2]
    base_azimuth = np.arctan2(towards_ur5[1], towards_ur5[0])
    T_base_world = invert(cell.T_world_ur5_base)
    to_tool0 = invert(cell.T_tool0_gripper)
    for fraction in TOUCH_HEIGHT_FRACTIONS:
        height = max(lo[2] + fraction * (hi[2] - lo[2]), cell.config.gripper.finger.length / 2 + 0.005)
        for offset in np.radians(TOUCH_AZIMUTH_OFFSETS_DEG):
            az = base_azimuth + offset
            outward = np.array([np.cos(az), np.sin(az), 0.0])
            start = np.array([axis[0], axis[1], height]) + outward * (radius + TOUCH_STANDOFF_M)
            T_start = _touch_gripper_pose(start, -outward, cell)
            T_above = T_start.copy()
            T_above[2, 3] += TOUCH_RISE_M
            descent = [make_T(T_start[:3, :3], T_start[:3, 3] + [0, 0, TOUCH_RISE_M * s])
                       for s in np.linspace(0, 1, PATH_SAMPLES)]
            approach = [make_T(T_start[:3, :3], T_start[:3, 3] - outward * (radius + TOUCH_STANDOFF_M) * s)
                        for s in np.linspace(0, 1, PATH_SAMPLES)]
            if not _path_clear(cell, descent + approach):
                continue
            q_seed = cell.ur5.joint_state().q
            above = cell.ur5.model.ik(T_base_world @ T_above @ to_tool0, q_seed=q_seed)
            start_ik = cell.ur5.model.ik(T_base_world @ T_start @ to_tool0, q_seed=above.q)
            if above.success and start_ik.success:
                return T_above, T_start, -outward, radius + TOUCH_STANDOFF_M
    raise CellError("no clear, reachable approach to the target's side was found; the scene is too dense "
                    "around the target for a side touch")


def make_touch(cell: SimCell, ur5: SafeArm) -> tuple[list[Contacts], dict]:
    """One guarded touch with the XELA outer pad; returns contacts (world frame) and a record."""
    cfg = cell.config
    for sensor in cell.tactile:
        sensor.start()
        sensor.bias(samples=20)
    cell.gripper.activate()
    cell.gripper.move(0.0, 0.1, 20.0)  # close the jaws: the touch uses a finger's back
    T_above, T_start, direction, max_travel = plan_touch(cell)
    T_base_world, to_tool0 = invert(cell.T_world_ur5_base), invert(cell.T_tool0_gripper)
    ur5.move_pose(T_base_world @ T_above @ to_tool0)
    ur5.move_pose(T_base_world @ T_start @ to_tool0, linear=True)
    result = guarded_touch(
        ur5, cell.tactile, T_base_world @ T_start @ to_tool0, T_base_world[:3, :3] @ direction,
        max_travel_m=max_travel, speed_m_s=TOUCH_SPEED_M_S,
        tau_f=min(s.tau_f for s in cfg.tactile), max_force_n=cfg.ur5.max_contact_force_n,
        max_sample_age_s=stale_after_s(cfg.tactile),
    )
    # Contacts from what the real cell knows too: the flange pose, the mount and the jaw opening.
    T_world_tool0 = cell.T_world_ur5_base @ ur5.tool_pose().T_base_tool
    opening = cell.gripper.status().width_m
    contacts = []
    for sensor, sc in zip(cell.tactile, cfg.tactile):
        frame = result.frames[sensor.name]
        found = world_contacts(frame.forces, frame.normalised, sensor.layout, T_world_tool0=T_world_tool0,
                               T_tool0_gripper=cell.T_tool0_gripper, gripper=cfg.gripper, opening_m=opening,
                               tau_f=sc.tau_f, t_ns=frame.t_ns)
        if len(found):
            contacts.append(found)
    record = {
        "sensor": TOUCH_SENSOR, "pad": "outer", "contacted": result.contacted,
        "approach_start_world": T_start[:3, 3].tolist(), "approach_direction_world": direction.tolist(),
        "travel_m": result.travel_m, "servo_steps": result.steps,
        "T_world_ur5_tool0_at_contact": (cell.T_world_ur5_base @ result.T_base_tool_at_contact).tolist()
        if result.contacted else None,
    }
    ur5.move_pose(T_base_world @ T_start @ to_tool0, linear=True)  # retract
    return contacts, record


def _replayed_view(cell: SimCell, camera) -> tuple:
    """A recorded frame instead of the simulated camera; the pose from its recorded flange pose."""
    with camera:
        frame = camera.capture()
        T_base_flange = getattr(camera, "last_flange_pose", None)
        intr = camera.intrinsics()
    if T_base_flange is None:
        raise CellError("the replayed recording has no flange pose for its first frame, so its cloud cannot be put "
                        "in the world frame; record with the arm connected (cell camera record --sim)")
    return cell.T_world_panda_base @ T_base_flange @ cell.T_flange_camera, frame, intr, None


def capture_snapshot(cell: SimCell, replay_camera=None) -> Snapshot:
    """One view (simulated, or replayed from a recording) and one touch."""
    ur5, panda = assembly.sim_arms(cell)
    if replay_camera is None:
        T_world_camera = take_view(cell, panda)
        frame, intr = cell.camera.capture(), cell.camera.intrinsics()
        truth = cell.camera.last_truth
    else:
        T_world_camera, frame, intr, truth = _replayed_view(cell, replay_camera)
    pts, cols, _ = depth_to_cloud(frame.depth, intr.K(), frame.depth_scale, depth_min_m=cell.config.camera.depth_min_m,
                                  depth_max_m=cell.config.camera.depth_max_m, colour=frame.colour)
    snap = Snapshot(cell, T_world_camera, frame, truth, apply(T_world_camera, pts), cols)
    snap.contacts, snap.touch = make_touch(cell, ur5)
    return snap


def run_snapshot(config_path: str | None, seed: int | None, out_dir: Path, camera_replay: Path | None = None) -> SnapshotReport:
    """Build the simulated cell, take a view and a touch, write them to ``out_dir``.

    With ``camera_replay`` the view comes from a recording (``cell camera record``)
    instead of the simulated camera; the touch still happens in the simulated world.
    """
    config = load_config(config_path or shipped_path("sim"))
    try:
        cell = SimCell(config, seed)
    except SceneError as exc:
        raise SceneError(f"seed {seed if seed is not None else config.simulation.seed}: the scene cannot be built: {exc}") from exc
    replay = open_camera(config.camera, replay_dir=camera_replay) if camera_replay else None
    with cell:
        snap = capture_snapshot(cell, replay)
    out_dir = Path(out_dir)
    tmp = out_dir.with_name(out_dir.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    snapshot_files.write_all(snap, tmp)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    points = np.vstack([c.points for c in snap.contacts]) if snap.contacts else np.zeros((0, 3))
    error = float(np.abs(cell.world.target.signed_distance(points)).mean() * 1000) if len(points) else float("nan")
    return SnapshotReport(out_dir, cell.seed, cell.world.target.shape.category, len(snap.cloud_world), len(points), error)
