"""Executing exploration actions on the cell's devices: one camera view, one guarded touch.

Each action moves its arm through ``SafeArm``, measures, and updates the shared
occupancy grid with that sensor's model (``perception.occupancy``). The devices
come together in :class:`ExplorationDevices`, built by the one small function
:func:`sim_exploration_devices` for the simulated cell.
"""

from dataclasses import dataclass

import numpy as np

from config.nominal import NominalGeometry
from config.schema import CellConfig
from controller.assembly import sim_arms
from controller.safe_motion import guarded_line
from controller.safety import LimitViolation, SafeArm
from controller.touch import guarded_touch, stale_after_s
from core.transforms import apply, invert, make_T
from perception.cloud import depth_to_cloud
from perception.occupancy import LogOdds, OccupancyGrid
from perception.tactile.contacts import Contacts, world_contacts

FAST_APPROACH_MARGIN_M = 0.01  # the guarded touch starts this far before the first cell not known free
# The way down to a touch's line and its fast part, guarded on the force reading: at 0.1 m/s a
# 500 Hz cycle is 0.2 mm, a few N on a stiff object, so the guard stops well under the 50 N stop.
APPROACH_SPEED_M_S = 0.1
KNOWN_FREE_P = 0.05  # below this occupancy probability (the prior is 0.2) a cell was observed free
BIAS_SAMPLES = 20  # unloaded samples per taxel baseline


@dataclass
class ExplorationDevices:
    """What the explore phase drives: both arms behind SafeArm, the camera, the taxels, the gripper."""

    config: CellConfig
    ur5: SafeArm
    panda: SafeArm
    camera: object
    tactile: list
    gripper: object
    T_world_ur5_base: np.ndarray
    T_tool0_gripper: np.ndarray
    T_world_panda_base: np.ndarray
    T_flange_camera: np.ndarray


def sim_exploration_devices(cell) -> ExplorationDevices:
    """The simulated cell's devices, the arms wrapped in their safety limits."""
    cfg = cell.config
    ur5, panda = sim_arms(cell)
    geo = NominalGeometry.of(cfg)  # the config's mounts: the world's true ones are the sim's own
    return ExplorationDevices(cfg, ur5, panda, cell.camera,
                              cell.tactile, cell.gripper, geo.T_world_ur5_base, geo.T_tool0_gripper,
                              geo.T_world_panda_base, geo.T_flange_camera)


def prepare_touching(dev: ExplorationDevices) -> float:
    """Stream and zero the taxels, then close the jaws (touches use the fingers' backs); returns the opening (m)."""
    for sensor in dev.tactile:
        sensor.start()
    zero_taxels(dev)
    dev.gripper.activate()
    dev.gripper.move(0.0, 0.1, 20.0)
    return float(np.clip(dev.gripper.status().width_m, 0.0, dev.config.gripper.stroke_m))


def zero_taxels(dev: ExplorationDevices) -> None:
    """Take the unloaded taxels' baseline again. The rest value drifts (XELA: counts per sqrt(s));
    after the views' minutes the drift alone crossed tau_f and stopped touches on nothing."""
    for sensor in dev.tactile:
        sensor.bias(samples=BIAS_SAMPLES)


def execute_view(dev: ExplorationDevices, view, grid: OccupancyGrid, segment, region=None) -> np.ndarray:
    """Move the camera to ``view``, capture, integrate its beams; returns the target segment's points (world).

    ``region`` (a ``TargetRegion``): returns outside the target's segment mark their cells as
    clutter, those inside it as the target's."""
    ex, cam = dev.config.exploration, dev.config.camera
    try:  # a refused command never reaches the arm: the camera stays where it was
        dev.panda.move_joints(view.q)
    except LimitViolation as exc:
        raise ViewRefused(str(exc), quantity=exc.quantity, value=exc.value, limit=exc.limit) from exc
    frame = dev.camera.capture(timeout_s=cam.frame_timeout_s)
    T_world_camera = dev.T_world_panda_base @ dev.panda.tool_pose().T_base_tool @ dev.T_flange_camera
    pts, _, pixels = depth_to_cloud(frame.depth, dev.camera.intrinsics().K(), frame.depth_scale,
                                    depth_min_m=cam.depth_min_m, depth_max_m=cam.depth_max_m,
                                    distortion=cam.intrinsics.distortion)  # the lens, as the declutter view does
    mask = np.asarray(segment(frame), bool)[pixels[:, 0], pixels[:, 1]]
    keep = (pixels[:, 0] % ex.view_stride_px == 0) & (pixels[:, 1] % ex.view_stride_px == 0)
    world = apply(T_world_camera, pts)
    ranges = np.linalg.norm(pts[keep], axis=1)
    dirs = (world[keep] - T_world_camera[:3, 3]) / ranges[:, None]
    sigma = ex.depth_sigma_0_m + ex.depth_sigma_k_per_m * pts[keep, 2] ** 2
    grid.integrate(np.broadcast_to(T_world_camera[:3, 3], dirs.shape), dirs, ranges, True,
                   model=LogOdds(ex.log_odds_free, ex.log_odds_occupied), hit_halfwidth=ex.hit_sigmas * sigma)
    if region is not None:
        region.mark_clutter(world[keep & ~mask])
        region.mark_target(world[mask & keep])
    return world[mask & keep]


class TouchRefused(LimitViolation):
    """SafeArm refused the way to a touch's start before the arm moved towards it: the candidate is infeasible."""


class ViewRefused(LimitViolation):
    """SafeArm refused the Panda's way to a view (its joint path leaves the workspace box, say): the
    candidate, filtered by its end pose alone, is infeasible from where the arm stands."""


@dataclass
class TouchOutcome:
    contacted: bool
    contacts: list[Contacts]
    fast_m: float  # travel at speed through cells known free
    guarded_m: float  # travel of the guarded part
    blocked: bool = False  # the force guard ended it before any taxel felt the contact


def execute_touch(dev: ExplorationDevices, touch, grid: OccupancyGrid, opening_m: float, region=None, *,
                  press_m: float = 0.001, speed_m_s: float | None = None, clear_m: float = 0.0) -> TouchOutcome:
    """Descend to the line's start, cross known-free space fast, touch guarded, retract; update the grid
    (and ``region``: the contacts' cells are the target's).

    ``press_m``: how far the touch goes on past the first contact (a clamped object, pressed by a
    whole flat finger face, needs less than a light one that slides). ``speed_m_s``: the guarded
    part's speed (default ``exploration.touch_speed_m_s``). ``clear_m``: travel (m) the caller
    knows clear besides the grid's free cells (the calibration's seen object)."""
    cfg, ex = dev.config, dev.config.exploration
    T_base_world, to_tool0 = invert(dev.T_world_ur5_base), invert(dev.T_tool0_gripper)
    tool = lambda T_world_gripper: T_base_world @ T_world_gripper @ to_tool0  # noqa: E731
    fast = max(known_free_travel(grid, touch), min(clear_m, touch.max_travel_m))
    T_start = touch.T_world_gripper_start
    T_guard = make_T(T_start[:3, :3], T_start[:3, 3] + touch.direction * fast)
    # The way down and the fast part run guarded on the arm's force reading: a finger meeting what
    # the view did not show (a neighbour's unseen side) ends the touch as blocked, not on a protective stop.
    approach = min(APPROACH_SPEED_M_S, dev.ur5.limits.max_tcp_speed_m_s)
    try:  # a refused command never reaches the arm: the arm stays where it was
        dev.ur5.move_joints(touch.q_above)
        zero_taxels(dev)  # above the line: the fingers are clear of every object there
        stopped = guarded_line(dev.ur5, tool(T_start), speed_m_s=approach)
    except LimitViolation as exc:
        raise TouchRefused(str(exc), quantity=exc.quantity, value=exc.value, limit=exc.limit) from exc
    if stopped is None:
        try:  # the envelope checks the whole arm along the line: its body may meet the table on the way in
            stopped = guarded_line(dev.ur5, tool(T_guard), speed_m_s=approach)
        except LimitViolation as exc:
            # back the way it came (the line it arrived on was accepted), then the candidate counts as infeasible
            dev.ur5.move_pose(dev.ur5.model.fk(touch.q_above), linear=True)
            raise TouchRefused(str(exc), quantity=exc.quantity, value=exc.value, limit=exc.limit) from exc
        if stopped is not None:
            _retract(dev, tool(T_start), touch.q_above)
            return TouchOutcome(False, [], stopped, 0.0, blocked=True)
    else:
        dev.ur5.move_pose(dev.ur5.model.fk(touch.q_above), linear=True)  # back up the line it came down
        return TouchOutcome(False, [], 0.0, 0.0, blocked=True)
    result = guarded_touch(dev.ur5, dev.tactile, tool(T_guard), T_base_world[:3, :3] @ touch.direction,
                           max_travel_m=min(touch.max_travel_m - fast, cfg.ur5.max_guarded_travel_m),
                           speed_m_s=ex.touch_speed_m_s if speed_m_s is None else speed_m_s,
                           tau_f=min(s.tau_f for s in cfg.tactile), max_force_n=cfg.ur5.max_contact_force_n,
                           max_sample_age_s=stale_after_s(cfg.tactile), press_m=press_m)
    contacts = _contacts(dev, result, opening_m) if result.contacted else []
    _retract(dev, tool(T_start), touch.q_above)
    # A contact's own cell and, after a force stop, the cell ahead of the pads stay unknown: what
    # stopped the arm may lie just beyond the pads (a bare finger end) or anywhere on the arm.
    swept = fast + (result.travel_m - grid.voxel if result.contacted or result.blocked else result.travel_m)
    touch_model = LogOdds(ex.log_odds_touch_free, ex.log_odds_touch_occupied)
    grid.integrate(touch.pad_points, np.tile(touch.direction, (len(touch.pad_points), 1)), max(swept, 0.0), False,
                   model=touch_model)
    for c in contacts:
        grid.mark_occupied(c.points, ex.log_odds_touch_occupied)
        if region is not None:
            region.mark_target(c.points)
    return TouchOutcome(result.contacted, contacts, fast, result.travel_m, result.blocked)


def _retract(dev: ExplorationDevices, T_base_tool_start: np.ndarray, q_above: np.ndarray) -> None:
    """Back along the touch line, then up. A press can leave a finger box grazing the table (the
    envelope's body check has no press-in allowance, its tool points do); the joint-space way up
    to the pose above is then the one the envelope accepts."""
    try:
        dev.ur5.move_pose(T_base_tool_start, linear=True)
    except LimitViolation:
        dev.ur5.move_joints(q_above)
        return
    dev.ur5.move_joints(q_above)


def known_free_travel(grid: OccupancyGrid, touch) -> float:
    """How far (m) every pad sample can move along the line through cells known free, less a margin."""
    first = grid.distance_to(touch.pad_points, touch.direction, touch.max_travel_m, KNOWN_FREE_P).min()
    return float(max(0.0, min(first, touch.max_travel_m) - FAST_APPROACH_MARGIN_M))


def _contacts(dev: ExplorationDevices, result, opening_m: float) -> list[Contacts]:
    """The contacting taxels at the touch's peak reading, placed by the flange pose of that moment."""
    frames = result.peak_frames or result.frames
    T_base_tool = result.T_base_tool_at_peak if result.peak_frames else dev.ur5.tool_pose().T_base_tool
    T_world_tool0 = dev.T_world_ur5_base @ T_base_tool
    found = []
    for sensor, sc in zip(dev.tactile, dev.config.tactile):
        frame = frames[sensor.name]
        c = world_contacts(frame.forces, frame.normalised, sensor.layout, T_world_tool0=T_world_tool0,
                           T_tool0_gripper=dev.T_tool0_gripper, gripper=dev.config.gripper, opening_m=opening_m,
                           tau_f=sc.tau_f, t_ns=frame.t_ns)
        if len(c):
            found.append(c)
    return found
