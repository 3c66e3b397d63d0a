"""The calibration's camera views: a survey that finds the object, more views spread round it,
and the object's points in each.

Wiring only (``calibration.plan`` chooses and segments, ``planning.views`` reaches). Every view
keeps its whole cloud in the camera frame with the flange pose the Panda reported at capture;
the object's points in it (the inputs of ``calibration.insitu``) are cut once a first extrinsic
is known (``calibration.table_plane`` from the same clouds). Views come at several distances and
aimed beside the object (``calibration.view_radii_m``, ``view_aim_offset_m``): from views that all
look straight at it from one distance, turning the camera about the point it looks at is nearly
invisible.
"""

from dataclasses import dataclass

import numpy as np

from calibration.insitu import CalibrationView
from calibration.plan import in_view, main_cluster, object_points, region, spread
from core.errors import LimitViolation, PerceptionError
from perception.cloud import depth_to_cloud
from planning.views import view_candidates

SURVEY_ELEVATION_DEG = (55.0, 85.0)
VIEW_ELEVATION_DEG = (30.0, 75.0)
CANDIDATES_PER_AIM = 6
OBSTACLE_RADIUS_M = 0.35  # points this close to the object that are not it: the fingers keep clear
MIN_OBJECT_POINTS = 50


@dataclass
class ObjectRegion:
    """Where the object is (world frame through an extrinsic, m) and what stands round it."""

    object_world: np.ndarray  # (N,3) the survey view's object points
    obstacles_world: np.ndarray  # (M,3) everything else above the table nearby
    lo: np.ndarray
    hi: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)


def capture(dev, q) -> CalibrationView:
    """Move the Panda to ``q``, capture: the whole cloud (camera frame, through the lens model) and T_base_flange."""
    cam = dev.config.camera
    dev.panda.move_joints(q)
    frame = dev.camera.capture(timeout_s=cam.frame_timeout_s)
    T_base_flange = dev.panda.tool_pose().T_base_tool
    intr = dev.camera.intrinsics()
    pts, _, _ = depth_to_cloud(frame.depth, intr.K(), frame.depth_scale, depth_min_m=cam.depth_min_m,
                               depth_max_m=cam.depth_max_m, distortion=intr.distortion)
    return CalibrationView(pts, T_base_flange)


def T_world_camera(dev, view: CalibrationView, X: np.ndarray) -> np.ndarray:
    return dev.T_world_panda_base @ view.T_base_flange @ X


def survey(dev, cfg, rng) -> CalibrationView:
    """Look down at ``calibration.object_hint_xyz`` from the highest reachable view."""
    hint = np.asarray(cfg.object_hint_xyz, float)
    candidates = [v for v in _candidates(dev, hint, dev.config.exploration.view_radius_m, SURVEY_ELEVATION_DEG, 16, rng)
                  if within_envelope(dev.panda, v.q)]
    if not candidates:
        raise PerceptionError(f"calibrate: no reachable survey view of calibration.object_hint_xyz={hint.tolist()}; "
                              "put the object within the Panda's reach and set the hint to where it stands")
    return capture(dev, max(candidates, key=lambda v: v.elevation_rad).q)


def find_object(dev, cfg, view: CalibrationView, X: np.ndarray, margin_m: float, rng) -> ObjectRegion:
    """The object near the hint in one view through extrinsic ``X``; the hint's box when nothing is there."""
    hint = np.asarray(cfg.object_hint_xyz, float)
    T_wc = T_world_camera(dev, view, X)
    r = cfg.survey_radius_m
    world = (T_wc[:3, :3] @ view.points_camera.T).T + T_wc[:3, 3]
    mask = object_points(view.points_camera, T_wc, hint - [r, r, 1.0], hint + [r, r, 1.0], cfg.table_clearance_m, rng)
    wide = np.array([OBSTACLE_RADIUS_M, OBSTACLE_RADIUS_M, 1.0])
    others = object_points(view.points_camera, T_wc, hint - wide, hint + wide, cfg.table_clearance_m, rng) & ~mask
    if mask.sum() < MIN_OBJECT_POINTS:
        return ObjectRegion(world[mask], world[others], hint - [r, r, hint[2]], hint + [r, r, hint[2]])
    obj = world[mask][main_cluster(world[mask])]
    lo, hi = region(obj, margin_m)
    lo[2] = 0.0  # it stands on the table: a view from above may see only its top
    return ObjectRegion(obj, world[others], lo, hi)


def object_view(dev, cfg, view: CalibrationView, X: np.ndarray, found: ObjectRegion, rng) -> CalibrationView:
    """The view's points inside the object's region (through ``X``) and above its own table plane."""
    mask = object_points(view.points_camera, T_world_camera(dev, view, X), found.lo, found.hi, cfg.table_clearance_m, rng)
    return CalibrationView(view.points_camera[mask], view.T_base_flange)


def plan_views(dev, cfg, found: ObjectRegion, first: CalibrationView, rng) -> list:
    """Reachable views in the envelope, each seeing the object's centre, farthest-first over distances,
    aims and directions from the ``first`` view (take the first ones that SafeArm lets the arm reach)."""
    centre = found.centre
    intr = dev.camera.intrinsics()
    K, size = intr.K(), (intr.width, intr.height)
    off = cfg.view_aim_offset_m
    aims = [centre] + [centre + off * np.array([np.cos(a), np.sin(a), 0.0]) for a in np.linspace(0, 2 * np.pi, 4, endpoint=False)]
    pool = []
    for radius in cfg.view_radii_m:
        for aim in aims:
            for v in _candidates(dev, aim, radius, VIEW_ELEVATION_DEG, CANDIDATES_PER_AIM, rng):
                if in_view(v.T_world_camera, centre, K, size) and within_envelope(dev.panda, v.q):
                    pool.append(v)
    if not pool:
        return []
    features = np.array([_feature(v.T_world_camera, centre) for v in pool])
    taken = _feature(T_world_camera(dev, first, dev.T_flange_camera), centre)
    return [pool[i] for i in spread(features, len(pool), taken=taken[None])]


def _feature(T_world_camera: np.ndarray, centre: np.ndarray) -> np.ndarray:
    return np.concatenate([T_world_camera[:3, 3] - centre, 0.5 * T_world_camera[:3, 2]])


def within_envelope(arm, q) -> bool:
    """True when the arm's whole body at ``q`` is inside its safety envelope (SafeArm would accept it)."""
    try:
        arm.envelope.check_configuration(q, "calibration view")
    except LimitViolation:
        return False
    return True


def _candidates(dev, centre, radius, elevation_deg, n, rng) -> list:
    return view_candidates(centre, radius_m=radius, n=n, rng=rng, model=dev.panda.model,
                           T_world_base=dev.T_world_panda_base, T_flange_camera=dev.T_flange_camera,
                           q_seed=dev.panda.joint_state().q, elevation_deg=elevation_deg)
