"""The calibration's touches: guarded UR5 touches spread over the object's top band and its top.

Wiring only. The object's region comes through the table-plane extrinsic (``calibration.
table_plane``): its height is right to millimetres, but sideways it keeps the start extrinsic's
in-plane error (the seen box lay 14 mm off in one trial), so the touches come in two stages. The
object is clamped, so nothing may press it but the pads: every line is kept only when its pad
meets the seen object first, with that object as far off as it may be (``pad_meets_first``).
First, side touches that pass with the object up to ``COARSE.across_m`` off, their fast
approach stopping that much earlier; once side contacts from two directions are in, the seen
surface is moved to where they found it (``calibration.plan.localise``), and the rest are
planned against it with ``FINE`` margins. Side touches run only in a band just under the top
(``SIDE_BAND_M``: the gripper housing, as wide as the closed fingers, stays above the object),
top touches (the XELA tip pad) only where the camera saw the top. Each touch is
``explore_actions.execute_touch`` (SafeArm, ``controller.touch``) after a transit above the object.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from calibration.plan import localise, seen_surface, spread, surface_points, touch_features
from controller.phases.explore_actions import TouchRefused, execute_touch
from core.errors import SafetyStop
from core.transforms import apply, invert, make_T
from perception.occupancy import OccupancyGrid
from planning.touches import first_meetings, pad_specs, touch_candidates

TRANSIT_CLEARANCE_M = 0.05  # fingertips travel between touches this far above the object's region
TRANSIT_SPEED_SCALE = 1.0  # of the arm's limits: the transit runs in free space above the object
SIDE_BAND_M = 0.028  # side touches within this of the object's top (pad centre to finger root ~3 cm)
TOP_SEEN_M = 0.006  # a top touch starts above a point the camera saw on the top, this close in xy
TOP_LAYER_M = 0.015  # points this close to the highest are the top
# The XELA pads only: the Contactile 3 x 3 pad covers a third of its finger's face, and on a clamped
# object the rest of that face met it unfelt until the UR5 protective-stopped (50 N, 6.7 mm deep).
TOUCH_SENSORS = ("xela",)
# A side pad's centre this far under the seen top at least: the top edge then meets the pad, where
# above it the edge met the bare face under the pad (50 N, a protective stop on the clamped box).
SIDE_UNDER_TOP_M = 0.004
# The bare face may meet the object this much before the pad (m): an edge on the clamped object
# reads ~16 N per mm (50 N at 3.1 mm), and the pad feels the first tenth of a newton.
BARE_LEAD_M = 0.001
PRESS_M = 0.0001  # past the first contact: a whole finger face on a clamped flat wall reads ~130 N per mm


@dataclass(frozen=True)
class Margins:
    """How far (m) the seen object may be off where the UR5 finds it: sideways and in height."""

    across_m: float
    height_m: float


# Before the touches found it: sideways the start extrinsic's in-plane error, in height the
# camera's per-capture range offset (2 mm sigma).
COARSE = Margins(0.012, 0.004)
FINE = Margins(0.003, 0.003)  # after: the contacts' scatter and the seen outline's edge pixels
LOCALISE_SPREAD = 0.2  # side contacts' directions (the smaller eigenvalue of their scatter) to localise
LOCALISE_MIN_SIDES = 3  # side contacts first: two lines of contacts fit any shift and turn exactly
LOCALISED_RMS_M = 0.002  # a localisation whose matched contacts lie farther is not trusted
# Nor one that turns or shifts the object more than the start extrinsic's error (2 cm and 5 deg,
# which the camera's ~0.5 m lever makes up to 5 cm sideways) can have put it off: a few contacts
# matched to the wrong walls fit those too.
LOCALISE_MAX_TURN_DEG = 6.0
LOCALISE_MAX_SHIFT_M = 0.05


@dataclass
class Touching:
    """What the touches gave: surface points (world, m) and their bookkeeping."""

    points: list = field(default_factory=list)  # (K,3) arrays, one per contacted touch
    facing: list = field(default_factory=list)  # (3,) per array: the outward normal its touch expects
    tried: int = 0
    contacted: int = 0
    refused: int = 0

    @property
    def cloud(self) -> np.ndarray:
        return np.vstack(self.points) if self.points else np.zeros((0, 3))

    @property
    def facing_rows(self) -> np.ndarray:
        """(N,3) ``facing`` repeated for every point of ``cloud``."""
        if not self.points:
            return np.zeros((0, 3))
        return np.vstack([np.tile(f, (len(p), 1)) for p, f in zip(self.points, self.facing)])


def touch_object(dev, cfg, found, budget: int, opening_m: float, *, action=None, progress=None) -> Touching:
    """Up to ``budget`` touches on the object in ``found`` (``views.ObjectRegion``)."""
    out = Touching()
    plan = plan_touches(dev, found, opening_m, cfg.touch_grid_m)
    ex = dev.config.exploration
    grid = OccupancyGrid(found.lo, found.hi, ex.voxel_m, clamp=ex.log_odds_clamp, prior=ex.prior_occupancy)  # nothing known free
    size = float(np.max(found.hi - found.lo))
    margins, done, side_directions = COARSE, [], []
    queue = plan.coarse_order(found.centre, size)
    while out.tried < budget and queue:
        i, meet = queue.pop(0)
        touch = plan.candidates[i]
        done.append((i, meet))
        if action is not None:
            action("touch", kind=touch.kind, pad=f"{touch.sensor}/{touch.pad}")
        try:
            transit(dev, touch.q_above, found.hi[2] + TRANSIT_CLEARANCE_M)
            outcome = execute_touch(dev, touch, grid, opening_m, press_m=PRESS_M, speed_m_s=cfg.touch_speed_m_s,
                                    clear_m=meet - cfg.touch_approach_m - margins.across_m)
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
                out.facing.append(-np.asarray(touch.direction, float))
            if touch.kind == "side":
                side_directions.append(touch.direction[:2])
        if margins is COARSE and spread_enough(side_directions) and plan.localise(out.cloud, out.facing_rows):
            margins = FINE
            queue = plan.fine_order(found.centre, size, done)
        if progress is not None:
            progress("touch", out.tried, budget, f"{out.contacted} contacted, {len(out.cloud)} points")
    if len(plan.candidates):
        transit(dev, None, found.hi[2] + TRANSIT_CLEARANCE_M)
    return out


def spread_enough(directions: list) -> bool:
    """True when side contacts came from directions far enough apart to fix the object sideways."""
    if len(directions) < LOCALISE_MIN_SIDES:
        return False
    d = np.asarray(directions, float)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return float(np.linalg.eigvalsh(d.T @ d / len(d))[0]) >= LOCALISE_SPREAD


@dataclass
class TouchPlan:
    """The touch lines on one object and the seen surface they are judged against (world, m)."""

    candidates: list
    solid: np.ndarray  # what the camera saw, the top carried down its outline
    surface: np.ndarray  # the seen top and the walls under its outline (what ``localise`` moves)
    normals: np.ndarray  # the surface's outward unit normals
    pitch_m: float
    moved: np.ndarray = field(default_factory=lambda: np.eye(4))  # where the touches put the seen surface

    def judged(self, indices, margins: Margins) -> list[tuple[int, float]]:
        """(index, predicted meeting travel) of the lines whose pad meets the seen solid first."""
        solid = apply(self.moved, self.solid)
        kept = []
        for i in indices:
            meet = pad_meets_first(self.candidates[i], solid, self.pitch_m, margins)
            if meet is not None:
                kept.append((i, meet))
        return kept

    def coarse_order(self, centre, size_m: float) -> list[tuple[int, float]]:
        """Side lines first, spread, then top lines: side contacts are what localise the object."""
        order = []
        for kind in ("side", "top"):
            judged = self.judged([i for i, c in enumerate(self.candidates) if c.kind == kind], COARSE)
            order += self._spread(judged, centre, size_m, [])
        return order

    def fine_order(self, centre, size_m: float, done: list[tuple[int, float]]) -> list[tuple[int, float]]:
        """The lines not yet touched that pass the fine margins on the moved surface, spread from those done."""
        taken = {i for i, _ in done}
        judged = self.judged([i for i in range(len(self.candidates)) if i not in taken], FINE)
        return self._spread(judged, centre, size_m, done)

    def localise(self, tactile: np.ndarray, facing: np.ndarray) -> bool:
        """Move the seen surface onto the contacts; False (and nothing moved) when they do not agree,
        or when the move is larger than the start extrinsic's error can make it."""
        for turn in (True, False):  # a turn the contacts fix poorly: the shift alone
            C, rms = localise(self.surface, self.normals, tactile, facing, turn=turn)
            turn_deg = abs(np.degrees(np.arctan2(C[1, 0], C[0, 0])))
            if np.isfinite(rms) and rms <= LOCALISED_RMS_M and turn_deg <= LOCALISE_MAX_TURN_DEG \
                    and np.linalg.norm(C[:3, 3]) <= LOCALISE_MAX_SHIFT_M:
                self.moved = C
                return True
        return False

    def _spread(self, judged, centre, size_m, done) -> list[tuple[int, float]]:
        if not judged:
            return []
        features = touch_features([self.candidates[i] for i, _ in judged], [m for _, m in judged], centre, size_m)
        taken = None
        if done:
            taken = touch_features([self.candidates[i] for i, _ in done], [m for _, m in done], centre, size_m)
        return [judged[k] for k in spread(features, len(judged), taken=taken)]


def plan_touches(dev, found, opening_m: float, grid_m: float) -> TouchPlan:
    """Side lines in the band under the top and top lines above seen top points, reachable and clear."""
    ex = dev.config.exploration
    top_z, top_points = seen_top(found)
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
    top = []
    if len(top_points):
        seen = cKDTree(top_points[:, :2])
        top = [c for c in candidates(found.lo, found.hi)
               if c.kind == "top" and seen.query(c.start[:2])[0] <= TOP_SEEN_M]
    floor_z = top_z - SIDE_BAND_M - 0.01
    if len(top_points):
        surface, normals = seen_surface(top_points, floor_z)
    else:
        surface, normals = found.object_world, np.tile([0.0, 0.0, 1.0], (len(found.object_world), 1))
    solid = np.vstack([found.object_world, surface[np.abs(normals[:, 2]) < 0.5]])
    kept = [c for c in side + top if c.sensor in TOUCH_SENSORS]
    return TouchPlan(kept, solid, surface, normals, ex.voxel_m)


def seen_top(found) -> tuple[float, np.ndarray]:
    """The seen top's height (world z, m; the 99th percentile) and its points (within ``TOP_LAYER_M``)."""
    if not len(found.object_world):
        return float(found.hi[2]), np.zeros((0, 3))
    top_z = float(np.percentile(found.object_world[:, 2], 99))
    return top_z, found.object_world[found.object_world[:, 2] > top_z - TOP_LAYER_M]


def pad_meets_first(touch, solid: np.ndarray, pitch_m: float, margins: Margins) -> float | None:
    """Where (travel, m) the touch first meets the seen solid when its pad meets it and the bare face
    does not meet it more than ``BARE_LEAD_M`` first, with the solid where it was seen and off to
    every side across the line (``margins``: sideways, and up and down); None otherwise. On a
    clamped object a bare part's contact is felt only by the arm's protective stop: a diagonal
    line's box corner that lands on the finger's edge beside the pad, a top edge under the pad."""
    a = margins.across_m
    b = margins.height_m if abs(touch.direction[2]) < 0.5 else a  # a side line's second axis is vertical
    first = np.inf
    for shift in ((0.0, 0.0), (a, 0.0), (-a, 0.0), (0.0, b), (0.0, -b)):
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
        dev.ur5.move_pose(T_base_world @ make_T(T_now[:3, :3], [*T_now[:2, 3], height_m]), linear=True,
                          speed_scale=TRANSIT_SPEED_SCALE)
    if q_above is None:
        return
    T_goal = dev.T_world_ur5_base @ dev.ur5.model.fk(q_above)
    dev.ur5.move_pose(T_base_world @ make_T(T_goal[:3, :3], [*T_goal[:2, 3], max(height_m, T_goal[2, 3])]), linear=True,
                      speed_scale=TRANSIT_SPEED_SCALE)
    dev.ur5.move_pose(T_base_world @ T_goal, linear=True, speed_scale=TRANSIT_SPEED_SCALE)
