"""`cell sim snapshot`: build a scene, take one Panda view and one UR5 touch on
the target, and write what the cell saw and felt next to the ground truth.

The job plans only from what a real cell knows: the nominal geometry of the config
(``NominalGeometry``; the simulated cell's true geometry differs by seeded
perturbations), the cell's work-area convention (the target stands near the table
centre), the camera's cloud and the arms' joint readings. The view looks at the work
area; the target is segmented from the cloud (``perception.target_segment``) and the
touch planned from its points, bounds and the other points seen. Ground truth is
read only through ``SceneTruth`` to score and record. The snapshot directory is
written to a temporary sibling and renamed into place.
"""

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from config.hand_geometry import T_gripper_finger, finger_box
from config.loader import load_config, shipped_path
from config.nominal import NominalGeometry
from config.schema import CellConfig
from controller import assembly, snapshot_files
from controller.safety import SafeArm
from controller.touch import guarded_touch, stale_after_s
from core.errors import CellError, SafetyStop, SceneError
from core.transforms import apply, invert, look_at, make_T
from drivers.camera import open_camera
from perception.cloud import depth_to_cloud
from perception.tactile.contacts import Contacts, world_contacts
from perception.target_segment import TargetEstimate, segment_target
from sim_fakes.world import SceneTruth, SimCell

WORK_CENTRE_WORLD = np.array([0.0, 0.0, 0.08])  # the cell's convention: the target stands near the table centre
VIEW_RADIUS_M = 0.55  # hemisphere radius around the target (DESIGN.md)
VIEW_ELEVATIONS_DEG = (55.0, 65.0, 45.0, 75.0)
VIEW_AZIMUTH_OFFSETS_DEG = (0.0, 20.0, -20.0, 40.0, -40.0)
TOUCH_SPEED_M_S = 0.03  # slow enough that a 500 Hz check stops within 0.06 mm of contact
TOUCH_STANDOFF_M = 0.02  # guarded travel starts this far outside the target's estimated radius
TOUCH_RISE_M = 0.12  # the tool arrives above the start point and descends, clear of clutter
# Pad-centre heights as fractions of the target's seen height: low enough that a light, tall
# target resists the touch (its tipping force m g r / h grows as h falls).
TOUCH_HEIGHT_FRACTIONS = (0.35, 0.3, 0.4, 0.25, 0.45, 0.5, 0.55, 0.6, 0.2, 0.65)
MAX_TAPER = np.tan(np.radians(15.0))
PAD_BAND_M = 0.012  # the pad's half-height (6 rows at 4.7 mm, nearly)
PAD_WIDEST_SLACK_M = 0.002  # the target may be this much wider elsewhere along the finger
TOUCH_AZIMUTH_OFFSETS_DEG = (0, 20, -20, 40, -40, 60, -60, 90, -90)
TOUCH_SENSOR = "xela"  # its outer pad (6x4) does the touch
PATH_SAMPLES = 12
PATH_SAMPLE_M = 0.008  # finger bodies are checked on a grid this fine
PATH_CLEARANCE_M = 0.006  # finger bodies keep this far from every seen point that is not the target
TRANSIT_CLEARANCE_M = 0.05  # the tool travels to the approach this far above everything seen


@dataclass
class Snapshot:
    """Everything a snapshot measured, ready to be written."""

    cell: SimCell
    T_world_camera: np.ndarray
    frame: object
    truth: object
    cloud_world: np.ndarray
    cloud_colours: np.ndarray
    target: TargetEstimate | None = None
    objects_at_view: list = field(default_factory=list)  # ground-truth record when the frame was taken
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

    stopped: str = ""

    def summary(self) -> str:
        text = (f"snapshot seed {self.seed} -> {self.out_dir}: target {self.target}, {self.cloud_points} cloud points, "
                f"{self.contacts} contacts (mean distance to the true surface {self.contact_error_mm:.2f} mm)")
        return text + (f"; the touch stopped: {self.stopped}" if self.stopped else "")


def take_view(geo: NominalGeometry, panda: SafeArm, centre=WORK_CENTRE_WORLD) -> np.ndarray:
    """Move the Panda so its camera looks at ``centre`` from the hemisphere; return the nominal T_world_camera."""
    towards_panda = geo.T_world_panda_base[:2, 3] - centre[:2]
    base_azimuth = np.arctan2(towards_panda[1], towards_panda[0])
    T_base_world = invert(geo.T_world_panda_base)
    for elevation in np.radians(VIEW_ELEVATIONS_DEG):
        for offset in np.radians(VIEW_AZIMUTH_OFFSETS_DEG):
            az = base_azimuth + offset
            eye = centre + VIEW_RADIUS_M * np.array([np.cos(elevation) * np.cos(az),
                                                     np.cos(elevation) * np.sin(az), np.sin(elevation)])
            T_base_flange = T_base_world @ look_at(eye, centre) @ invert(geo.T_flange_camera)
            if panda.model.ik(T_base_flange, q_seed=panda.joint_state().q).success:
                panda.move_pose(T_base_flange)
                return geo.T_world_panda_base @ panda.tool_pose().T_base_tool @ geo.T_flange_camera
    raise CellError("no camera view on the hemisphere around the work area is reachable by the Panda; "
                    "check geometry.T_world_panda_base")


def _touch_gripper_pose(pad_centre: np.ndarray, direction: np.ndarray, config: CellConfig, opening_m: float,
                        taper: float = 0.0) -> np.ndarray:
    """T_world_gripper that puts the XELA outer pad's centre at ``pad_centre``, facing ``direction``.

    The fingers hang down (gripper z = world -z), tilted by the target's ``taper`` (dr/dz)
    so that the pad's face lies along the target's side, and the left finger's outer
    face (gripper +y) points along the horizontal approach direction.
    """
    z = np.array([0.0, 0.0, -1.0]) + taper * direction  # wider below (taper < 0): the tip stands off
    z /= np.linalg.norm(z)
    y = direction - (direction @ z) * z
    y /= np.linalg.norm(y)
    R = np.column_stack([np.cross(y, z), y, z])
    g = config.gripper
    pad_in_gripper = np.array([0.0, opening_m / 2 + g.finger.thickness, g.finger_root_z_m + g.finger.length / 2])
    return make_T(R, pad_centre - R @ pad_in_gripper)


def _taper(target: TargetEstimate, z: float, half_span: float) -> float:
    """dr/dz of the target's side about its axis over z +- half_span (least squares), within +-tan 15 deg."""
    band = target.points[np.abs(target.points[:, 2] - z) <= half_span]
    if len(band) < 20 or np.ptp(band[:, 2]) < half_span:
        return 0.0
    r = np.linalg.norm(band[:, :2] - target.axis_xy, axis=1)
    keep = r >= np.percentile(r, 50)  # the silhouette side, not points curving away from the camera
    slope = np.polyfit(band[keep, 2], r[keep], 1)[0]
    return float(np.clip(slope, -MAX_TAPER, MAX_TAPER))


def _path_clear(config: CellConfig, obstacles: cKDTree | None, T_world_gripper_path: list[np.ndarray],
                opening_m: float) -> bool:
    """Finger bodies stay clear of every seen point that is not the target, and of the table, along the path."""
    half, centre = finger_box(config.gripper)
    g = [np.linspace(-1, 1, max(2, int(np.ceil(2 * h / PATH_SAMPLE_M)) + 1)) for h in half]
    corners = centre + half * np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    for T_wg in T_world_gripper_path:
        for finger in ("left", "right"):
            pts = apply(T_wg @ T_gripper_finger(config.gripper, finger, opening_m), corners)
            if pts[:, 2].min() < 0.003:
                return False
            if obstacles is not None and obstacles.query(pts, distance_upper_bound=PATH_CLEARANCE_M)[0].min() < np.inf:
                return False
    return True


def _radius_near(target: TargetEstimate, z: float, half_span: float) -> float:
    """The target's seen radius (m, 95th percentile about its axis) in the band z +- half_span."""
    band = target.points[np.abs(target.points[:, 2] - z) <= half_span]
    if len(band) < 5:
        return target.radius_m
    return float(np.percentile(np.linalg.norm(band[:, :2] - target.axis_xy, axis=1), 95))


def _pad_heights(target: TargetEstimate, finger_length: float) -> list[float]:
    """Pad-centre heights where the pad, not the finger's tip or root, meets the target first.

    The finger spans the pad centre +- length/2; the pad is what touches when the target
    is about as wide at the pad as anywhere along that span. Lower heights come first (see
    TOUCH_HEIGHT_FRACTIONS): low touches tip a light, tall target least.
    """
    lo, hi = target.lo[2], target.hi[2]
    floor = finger_length / 2 + 0.005
    candidates = [max(lo + f * (hi - lo), floor) for f in TOUCH_HEIGHT_FRACTIONS]
    good = [h for h in candidates
            if _radius_near(target, h, PAD_BAND_M) >= _radius_near(target, h, finger_length / 2) - PAD_WIDEST_SLACK_M]
    return good or candidates


def plan_touch(config: CellConfig, geo: NominalGeometry, target: TargetEstimate, ur5_model, q_now, opening_m: float):
    """Choose a clear, reachable horizontal approach to the segmented target's side."""
    lo, hi, axis = target.lo, target.hi, target.axis_xy
    # The descent must miss everything seen (a lid overhanging the target too); the approach all but the target.
    everything = cKDTree(np.vstack([target.points, target.others]))
    obstacles = cKDTree(target.others) if len(target.others) else None
    towards_ur5 = geo.T_world_ur5_base[:2, 3] - axis
    base_azimuth = np.arctan2(towards_ur5[1], towards_ur5[0])
    T_base_world, to_tool0 = invert(geo.T_world_ur5_base), invert(geo.T_tool0_gripper)
    seen_top = max(hi[2], target.others[:, 2].max() if len(target.others) else 0.0)
    top = seen_top + config.gripper.finger.length / 2 + TRANSIT_CLEARANCE_M  # the fingertips pass above all seen
    for height in _pad_heights(target, config.gripper.finger.length):
        radius = _radius_near(target, height, config.gripper.finger.length)
        for offset in np.radians(TOUCH_AZIMUTH_OFFSETS_DEG):
            az = base_azimuth + offset
            outward = np.array([np.cos(az), np.sin(az), 0.0])
            start = np.array([axis[0], axis[1], height]) + outward * (radius + TOUCH_STANDOFF_M)
            T_start = _touch_gripper_pose(start, -outward, config, opening_m,
                                          _taper(target, height, config.gripper.finger.length / 2))
            rise = max(TOUCH_RISE_M, top - height)
            T_above = T_start.copy()
            T_above[2, 3] += rise
            descent = [make_T(T_start[:3, :3], T_start[:3, 3] + [0, 0, rise * s])
                       for s in np.linspace(0, 1, PATH_SAMPLES)]
            approach = [make_T(T_start[:3, :3], T_start[:3, 3] - outward * (radius + TOUCH_STANDOFF_M) * s)
                        for s in np.linspace(0, 0.7, PATH_SAMPLES)]  # the target's own side is where it stops
            if not (_path_clear(config, everything, descent, opening_m)
                    and _path_clear(config, obstacles, approach, opening_m)):
                continue
            above = ur5_model.ik(T_base_world @ T_above @ to_tool0, q_seed=q_now)
            start_ik = ur5_model.ik(T_base_world @ T_start @ to_tool0, q_seed=above.q)
            if above.success and start_ik.success:
                return T_above, T_start, -outward, radius + TOUCH_STANDOFF_M
    raise CellError("no clear, reachable approach to the target's side was found; the scene is too dense "
                    "around the target for a side touch")


def _transit(arm: SafeArm, T_base_tool_goal: np.ndarray) -> None:
    """Rise straight up to the goal's height (when lower), then move there: a joint-space arc from
    low down can sweep the fingers through the scene."""
    T_now = arm.tool_pose().T_base_tool
    if T_now[2, 3] < T_base_tool_goal[2, 3]:
        T_up = T_now.copy()
        T_up[2, 3] = T_base_tool_goal[2, 3]
        arm.move_pose(T_up, linear=True)
    arm.move_pose(T_base_tool_goal)


def make_touch(cell: SimCell, ur5: SafeArm, target: TargetEstimate) -> tuple[list[Contacts], dict]:
    """One guarded touch with the XELA outer pad on the segmented target; contacts (world frame) and a record."""
    cfg, geo = cell.config, NominalGeometry.of(cell.config)
    for sensor in cell.tactile:
        sensor.start()
        sensor.bias(samples=20)
    gripper = cell.gripper
    gripper.activate()
    gripper.move(0.0, 0.1, 20.0)  # close the jaws: the touch uses a finger's back
    opening = gripper.status().width_m
    T_above, T_start, direction, max_travel = plan_touch(cfg, geo, target, ur5.model, ur5.joint_state().q, opening)
    T_base_world, to_tool0 = invert(geo.T_world_ur5_base), invert(geo.T_tool0_gripper)
    record = {"sensor": TOUCH_SENSOR, "pad": "outer", "contacted": False, "planned_from": "segmented cloud",
              "approach_start_world": T_start[:3, 3].tolist(), "approach_direction_world": direction.tolist()}
    try:
        _transit(ur5, T_base_world @ T_above @ to_tool0)
        ur5.move_pose(T_base_world @ T_start @ to_tool0, linear=True)
        result = guarded_touch(
            ur5, cell.tactile, T_base_world @ T_start @ to_tool0, T_base_world[:3, :3] @ direction,
            max_travel_m=max_travel, speed_m_s=TOUCH_SPEED_M_S,
            tau_f=min(s.tau_f for s in cfg.tactile), max_force_n=cfg.ur5.max_contact_force_n,
            max_sample_age_s=stale_after_s(cfg.tactile),
        )
    except SafetyStop as exc:  # the arm hit something the view did not show: an outcome, recorded
        record["stopped"] = str(exc)
        return [], record
    # Contacts from what the real cell knows too: the flange pose, the nominal mount and the jaw opening.
    T_world_tool0 = geo.T_world_ur5_base @ ur5.tool_pose().T_base_tool
    opening = gripper.status().width_m
    contacts = []
    for sensor, sc in zip(cell.tactile, cfg.tactile):
        frame = result.frames[sensor.name]
        found = world_contacts(frame.forces, frame.normalised, sensor.layout, T_world_tool0=T_world_tool0,
                               T_tool0_gripper=geo.T_tool0_gripper, gripper=cfg.gripper, opening_m=opening,
                               tau_f=sc.tau_f, t_ns=frame.t_ns)
        if len(found):
            contacts.append(found)
    record.update({
        "contacted": result.contacted, "travel_m": result.travel_m, "servo_steps": result.steps,
        "T_world_ur5_tool0_at_contact": (geo.T_world_ur5_base @ result.T_base_tool_at_contact).tolist()
        if result.contacted else None,
    })
    ur5.move_pose(T_base_world @ T_start @ to_tool0, linear=True)  # retract
    return contacts, record


def _replayed_view(geo: NominalGeometry, camera) -> tuple:
    """A recorded frame instead of the simulated camera; the pose from its recorded flange pose."""
    with camera:
        frame = camera.capture()
        T_base_flange = getattr(camera, "last_flange_pose", None)
        intr = camera.intrinsics()
    if T_base_flange is None:
        raise CellError("the replayed recording has no flange pose for its first frame, so its cloud cannot be put "
                        "in the world frame; record with the arm connected (cell camera record --sim)")
    return geo.T_world_panda_base @ T_base_flange @ geo.T_flange_camera, frame, intr, None


def capture_snapshot(cell: SimCell, replay_camera=None, target: TargetEstimate | None = None) -> Snapshot:
    """One view (simulated, or replayed from a recording) and one touch.

    The touch is planned on the target segmented from the view, unless a benchmark
    passes ``target`` (from its named oracle) to isolate the touch from segmentation.
    """
    geo = NominalGeometry.of(cell.config)
    ur5, panda = assembly.sim_arms(cell)
    if replay_camera is None:
        T_world_camera = take_view(geo, panda)
        frame, intr = cell.camera.capture(), cell.camera.intrinsics()
        truth = cell.camera.last_truth
    else:
        T_world_camera, frame, intr, truth = _replayed_view(geo, replay_camera)
    cam = cell.config.camera
    pts, cols, _ = depth_to_cloud(frame.depth, intr.K(), frame.depth_scale, depth_min_m=cam.depth_min_m,
                                  depth_max_m=cam.depth_max_m, colour=frame.colour, distortion=intr.distortion)
    snap = Snapshot(cell, T_world_camera, frame, truth, apply(T_world_camera, pts), cols,
                    objects_at_view=SceneTruth(cell).objects_record())  # recorded, not planned with
    snap.target = target or segment_target(snap.cloud_world, snap.cloud_colours, WORK_CENTRE_WORLD[:2])
    snap.contacts, snap.touch = make_touch(cell, ur5, snap.target)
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
    truth = SceneTruth(cell)  # scoring only
    return SnapshotReport(out_dir, cell.seed, truth.target_category(), len(snap.cloud_world), len(points),
                          truth.target_surface_error_mm(points), snap.touch.get("stopped", ""))
