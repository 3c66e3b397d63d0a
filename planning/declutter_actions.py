"""Grasp and push actions that remove one object in the declutter phase.

Pure geometry on what the top view saw (world frame, m); every candidate is
checked for IK reachability of the UR5 and for collision of its links and gripper
body with the table and the other objects' boxes (``planning.kinematics``), for the
fingers' clearance from the other objects' clouds, and, when the context carries the
arm's safety envelope, against that envelope (floor slab, static obstacles, tool
points), so that ``SafeArm`` never refuses a plan this module kept.

- Grasp: top-down and antipodal. The jaws close along a horizontal axis ``c``;
  the object's footprint must be narrower along ``c`` than the stroke allows, and
  its two extreme points along +-c (the contacts) must both lie under the finger
  pads, so the closing line passes through both. Candidates: the footprint's
  narrow axis and turns of it. The object is carried to the drop zone.
- Push: the closed fingers stand behind the object and sweep it straight away
  from the target (and at turns of that direction) by ``push_distance_m``; the
  swept footprint, and the fingers' own sweep, must keep clear of the target and
  the object stay on the table.
- What an object lies on is hidden under it: a grasp of an object lying on another
  (or seen covering the target) keeps its fingertips above the object's own seen
  bottom and above what it lies on, and a sweep off the target passes only under a
  flat object's seen surface, never through the target's hidden top.
- Joint-space moves happen with the fingertips above every object seen
  (``TRANSIT_CLEARANCE_M``), checked at samples along the joint path; descents,
  lifts and sweeps are straight lines.

Objects are duck-typed: ``name``, ``points`` (N, 3), ``footprint`` (K, 2) and
``height_m`` (top above the table), as ``perception.segmentation`` gives them.
"""

from dataclasses import dataclass, field

import numpy as np

from config.schema import Box as WorkspaceBox, DeclutterConfig, GripperConfig
from core.polygons import contains, convex_footprint, intersection_area, polygon_distance
from core.transforms import invert, make_T
from planning.collision import Box, table_box
from planning.kinematics import RobotModel
from perception.segmentation import flat_level
from planning.touches import _body_clear

GRASP_TURNS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 90.0)
EDGE_AXIS_MIN_M = 0.02  # a footprint side this long is a face the jaws may close on
SAME_AXIS_COS = np.cos(np.radians(5.0))  # closing axes within 5 deg are one
PUSH_TURNS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
FINGER_MARGIN_M = 0.004  # clearance kept between a finger and anything it must not touch
PUSH_STANDOFF_M = 0.008  # the fingers come down this far behind the object
TARGET_CLEARANCE_M = 0.01  # a pushed object's sweep keeps this far from the target
TABLE_MARGIN_M = 0.03  # a pushed object stays this far inside the table's edge
MIN_TIP_Z_M = 0.004
CONTACT_BAND_M = 0.006  # footprint points this close to a jaw's extreme count as its contact
LIFT_M = 0.15  # a grasped object is lifted at least this far above its grasp
CARRY_CLEARANCE_M = 0.01  # a carried object's lowest possible point passes this far above the tallest object seen
TRANSIT_CLEARANCE_M = 0.05  # joint-space moves start and end with the fingertips this far above every object seen
JOINT_PATH_SAMPLES = 16  # a joint-space move is checked at this many configurations along it
LID_BITE_M = 0.003  # sweeping a flat object off the target, the fingertips are this far below its seen level
# Pinching a flat object beside what it lies on, this far under its seen level: a 3 mm bite plus the 2 mm
# the fingertips stand off their planned height (the arm's and mount's true geometry: a 4.4 mm lid kept
# 1.4 mm of a planned 3.5 mm bite, and the jaws slid over it).
LID_PINCH_BITE_M = 0.005
# A flat top is pinched this far below its seen level at most (the grip a shallow grasp keeps,
# MIN_GRIP_M), over the target no lower than its own seen bottom: a top view reads flat tops 1-3 mm
# high (depth noise through the 3x3 median), and the simulated jaws slide over an edge they overlap by
# 4 mm or less (a can's, a cap's), so a 3 mm bite closed on air (a bottle's cap, 10 misses; a can read
# as lying on the target, then the closed fingers inside its top edge protective-stopped the UR5).
LID_GRIP_M = 0.012
RETRIES_PER_KIND = 2  # a grasp or push that failed this often at one place is not tried there again
FLAT_MIN_SHARE = 0.6  # an object on the target is swept off only when this share of its seen points lies at one level
MIN_GRIP_M = 0.012  # a grasp made shallower to keep the gripper body clear still holds this much of the object
# The envelope's tool box over the fingers' whole stroke (config/safety_limits.py): against the scene's
# objects the fingers are checked where they really go (``_points_in_finger``), not over the stroke.
STROKE_BOX = "fingers"


@dataclass(frozen=True)
class Step:
    """One executor step: ``move`` to ``T_world_gripper`` (``linear`` or joint space), or set ``gripper`` width."""

    kind: str  # "move" | "gripper"
    label: str
    T_world_gripper: np.ndarray | None = None
    linear: bool = False
    width_m: float = 0.0
    force_n: float | None = None  # gripper steps: the grip force (N); None: the executor's default
    # A linear move into what the view may not show all of (descents, the sweep): the executor runs
    # it guarded by the arm's force reading, so an unseen obstacle ends it before a protective stop.
    guarded: bool = False


@dataclass
class ActionPlan:
    """A checked action on ``name``: ``kind`` grasp or push, and the steps that execute it."""

    kind: str
    name: str
    steps: list[Step]
    detail: dict = field(default_factory=dict)


@dataclass
class ActionContext:
    """Everything a plan is checked against; poses 4x4 (m)."""

    model: RobotModel
    T_world_base: np.ndarray
    T_tool0_gripper: np.ndarray
    gripper: GripperConfig
    declutter: DeclutterConfig
    workspace: WorkspaceBox
    table_size_xy: tuple[float, float]
    q_seed: np.ndarray
    envelope: object | None = None  # planning.envelope.Envelope of the UR5 (SafeArm.envelope)

    def T_base_tool0(self, T_world_gripper: np.ndarray) -> np.ndarray:
        return invert(self.T_world_base) @ T_world_gripper @ invert(self.T_tool0_gripper)

    @property
    def tip_offset_m(self) -> float:
        """Gripper origin to fingertips along gripper z (m)."""
        return self.gripper.finger_root_z_m + self.gripper.finger.length


def gripper_down(tip_xyz, closing_axis_xy, ctx: ActionContext) -> np.ndarray:
    """T_world_gripper with the fingers pointing down, closing along ``closing_axis_xy``, tips at ``tip_xyz``."""
    y = np.array([closing_axis_xy[0], closing_axis_xy[1], 0.0])
    y /= np.linalg.norm(y)
    z = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([np.cross(y, z), y, z])
    return make_T(R, np.asarray(tip_xyz, float) - z * ctx.tip_offset_m)


def raised(T: np.ndarray, dz: float) -> np.ndarray:
    out = T.copy()
    out[2, 3] += dz
    return out


def reachable(poses: list[np.ndarray], ctx: ActionContext, obstacles: list[Box],
              linear: list[bool] | None = None) -> tuple[bool, str]:
    """IK for every pose in turn (each seeded by the last), inside the workspace, without collision.

    ``linear[i]`` False (the default for every pose) means pose i is reached by a joint-space move from
    the one before (the first from ``ctx.q_seed``): that path is checked at ``JOINT_PATH_SAMPLES``
    configurations with the fingers counting against the scene, and so is the way back to ``q_seed``
    (the executor returns the arm there after every action). The path is taken straight in joint
    space; the arm's time-optimal trajectory stays close to it."""
    linear = [False] * len(poses) if linear is None else linear
    q = ctx.q_seed
    for T, is_line in zip(poses, linear):
        tip = T[:3, 3] + T[:3, 2] * ctx.tip_offset_m
        for point in (T[:3, 3], tip):
            if not ctx.workspace.contains(point):
                return False, f"a gripper point {np.round(point, 3).tolist()} leaves the workspace"
        solution = ctx.model.ik(ctx.T_base_tool0(T), q_seed=q, n_seeds=4)
        if not solution.success:
            return False, f"no IK solution at gripper position {np.round(T[:3, 3], 3).tolist()}"
        if _collides(ctx.model, solution.q, obstacles):
            return False, f"the arm collides at gripper position {np.round(T[:3, 3], 3).tolist()}"
        if not _body_clear(ctx.envelope, [solution.q]):
            return False, f"the safety envelope refuses gripper position {np.round(T[:3, 3], 3).tolist()}"
        if not is_line and _path_collides(ctx.model, q, solution.q, obstacles):
            return False, f"the joint move to gripper position {np.round(T[:3, 3], 3).tolist()} sweeps through the scene"
        q = solution.q
    if _path_collides(ctx.model, q, ctx.q_seed, obstacles):
        return False, "the joint move back to the start posture sweeps through the scene"
    return True, ""


def _path_collides(model: RobotModel, q0, q1, obstacles: list[Box]) -> bool:
    """Any collision (the fingers' stroke box included) strictly between ``q0`` and ``q1`` in joint space."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    for s in np.linspace(0.0, 1.0, JOINT_PATH_SAMPLES + 2)[1:-1]:
        if model.collision_report(q0 + s * (q1 - q0), obstacles).pairs:
            return True
    return False


def _collides(model: RobotModel, q, obstacles: list[Box]) -> bool:
    """Self-collision, or a link or tool box in an obstacle; the stroke box counts against the table only."""
    scene = {b.name for b in obstacles[1:]}
    return any(not (a == STROKE_BOX and b in scene) for a, b in model.collision_report(q, obstacles).pairs)


def obstacle_boxes(others, ctx: ActionContext) -> list[Box]:
    """The table (first) and each other object's upright bounding box, in the UR5 base frame; a box's top
    is the object's top (``height_m``, robust to depth noise) plus FINGER_MARGIN_M."""
    T_base_world = invert(ctx.T_world_base)
    boxes = [table_box(0.0, ctx.table_size_xy[0] / 2, ctx.table_size_xy[1] / 2).expressed_in(T_base_world)]
    for o in others:
        if not len(o.points) or not np.isfinite(o.height_m):
            continue
        lo, hi = o.points.min(axis=0), o.points.max(axis=0)
        hi[2], lo[2] = max(o.height_m + FINGER_MARGIN_M, 0.002), 0.0
        half = np.maximum((hi - lo) / 2, 1e-3)
        boxes.append(Box(o.name, half, T_base_world @ make_T(np.eye(3), (lo + hi) / 2)))
    return boxes


def _points_in_finger(points: np.ndarray, centre_xy, along, across, half_along, half_across, z_min) -> bool:
    """Any point inside a finger's vertical column (rectangle in xy, above ``z_min``)?"""
    if not len(points):
        return False
    d = points[:, :2] - centre_xy
    inside = (np.abs(d @ along) <= half_along) & (np.abs(d @ across) <= half_across) & (points[:, 2] >= z_min)
    return bool(inside.any())


def _other_points(others) -> np.ndarray:
    pts = [o.points for o in others if len(o.points)]
    return np.vstack(pts) if pts else np.zeros((0, 3))


def seen_bottom(obj) -> float:
    """Lowest of the object's seen surface above the table (m): ``bottom_m`` from the segmentation, else its
    lowest point."""
    bottom = getattr(obj, "bottom_m", float("nan"))
    if np.isfinite(bottom):
        return float(bottom)
    return float(obj.points[:, 2].min()) if len(obj.points) else 0.0


def seen_level(obj) -> tuple[float, float]:
    """(level m, share): the level most of the object's seen surface lies at and the share of its points
    there (``level_m``/``flat_share`` from the segmentation, else from its points' heights)."""
    level = getattr(obj, "level_m", float("nan"))
    if np.isfinite(level):
        return float(level), float(getattr(obj, "flat_share", 0.0))
    return flat_level(obj.points[:, 2])


def support_floor(obj, others, target, cfg: DeclutterConfig) -> tuple[float, bool, float, float] | None:
    """(lowest fingertip height m, pinch, base m, own m) that stays clear of what ``obj`` lies on, or None
    when it lies on nothing; ``base`` is the highest seen top of what it lies on (0 when none is seen),
    ``own`` the lowest from ``obj``'s own seen surface alone (fingers that close beside what it lies on,
    never over it, need only that).

    ``obj`` lies on another object when their footprints share ``min_overlap_area_m2`` and its top is
    ``overlap_height_margin_m`` higher (the graph's overlap rule), or when it is seen covering the target.
    What it lies on is hidden under it, so the fingertips stay above the seen tops of what it lies on (plus
    a finger margin) and above its own seen bottom; a flat object (a lid: ``FLAT_MIN_SHARE`` of its seen
    surface at one level) is pinched by its edge (``pinch`` True), at least ``LID_BITE_M`` under its level
    and down to ``LID_GRIP_M`` under it (over the target not below its own seen bottom)."""
    under = [o for o in others if np.isfinite(o.height_m) and o.height_m + cfg.overlap_height_margin_m < obj.height_m
             and intersection_area(obj.footprint, o.footprint) >= cfg.min_overlap_area_m2]
    covers = target is not None and getattr(obj, "covers_target", False)
    if not under and not covers:
        return None
    tops = [o.height_m for o in under]
    if covers and np.isfinite(target.height_m):
        tops.append(target.height_m)
    level, share = seen_level(obj)
    flat = share >= FLAT_MIN_SHARE
    on_target = covers or any(getattr(o, "is_target", False) or o is target for o in under)
    if not flat:
        own = seen_bottom(obj)
    elif on_target:  # no lower than its seen bottom (the target's true top may hide just under it), but
        # at least the sweep's bite: a lid seen only from above has its seen bottom 1-2 mm under its level
        own = min(max(level - LID_GRIP_M, seen_bottom(obj)), level - LID_BITE_M)
    else:
        own = level - LID_GRIP_M
    return max([own, *(t + FINGER_MARGIN_M for t in tops)]), flat, max(tops, default=0.0), own


def _unknown_height(others) -> list[np.ndarray]:
    """Where the objects whose height is unknown (no depth: glass) may stand (their ``keep_out`` region,
    else their footprint): a finger may come down nowhere over them, however high they stand."""
    unknown = [o for o in others if not np.isfinite(o.height_m)]
    regions = [np.asarray(o.keep_out if getattr(o, "keep_out", None) is not None else o.footprint) for o in unknown]
    return [r for r in regions if len(r) >= 3]


def _over_unknown(region: np.ndarray, unknown: list[np.ndarray]) -> bool:
    return any(polygon_distance(region, fp) < FINGER_MARGIN_M for fp in unknown)


def _outlines(others, target) -> list[tuple[np.ndarray, float]]:
    """(seen outline, top m) of every other object of known height. The target's top counts as high as
    the seen bottom of anything seen covering it: under a lid or behind a slab its seen top is a low
    sliver (216 mm seen of 253)."""
    out = []
    for o in others:
        if not np.isfinite(o.height_m) or len(o.footprint) < 3:
            continue
        top = o.height_m
        if o is target:
            top = max([top, *(seen_bottom(c) for c in others if getattr(c, "covers_target", False))])
        out.append((np.asarray(o.footprint), top))
    return out


def _inside_outline(column: np.ndarray, outlines, tip_z: float) -> bool:
    """A finger's column (world xy polygon) over another object's seen outline, with the fingertips below
    its top (plus a margin). Its seen points alone miss what shows no depth inside the outline: a
    transparent lid on the target; a finger came down on such a lid (protective stop, bench seed 5)."""
    return any(tip_z < top + FINGER_MARGIN_M and polygon_distance(column, fp) < FINGER_MARGIN_M
               for fp, top in outlines)


def _finger_sweep(start_xy, end_xy, d, half_along, half_across) -> np.ndarray:
    """Convex polygon (world xy) the closed fingers cover from ``start_xy`` to ``end_xy`` (push along ``d``)."""
    x = np.array([-d[1], d[0]])
    corners = [c + sa * d * half_along + sx * x * half_across for c in (start_xy, end_xy)
               for sa in (-1, 1) for sx in (-1, 1)]
    return convex_footprint(np.array(corners))


def _transit_tip_z(obj, others) -> float:
    """Fingertip height (m) for joint-space moves: above the tallest object seen."""
    tops = [o.height_m for o in [obj, *others] if np.isfinite(o.height_m)]
    return max(tops, default=0.0) + TRANSIT_CLEARANCE_M


def _rot(v, deg):
    a = np.radians(deg)
    return np.array([np.cos(a) * v[0] - np.sin(a) * v[1], np.sin(a) * v[0] + np.cos(a) * v[1]])


def closing_axes(footprint: np.ndarray) -> list[np.ndarray]:
    """Closing axes (unit, world xy) to try on a convex footprint: across each of its sides at least
    ``EDGE_AXIS_MIN_M`` long, the narrowest first (the jaws then close on two faces, not on two
    corners: a leaning slab's footprint is a turned parallelogram whose principal axes meet its sides
    at 10-20 deg), then the footprint's narrow principal axis and its turns (``GRASP_TURNS_DEG``)."""
    fp = footprint
    centre = fp.mean(axis=0)
    cov = np.cov((fp - centre).T) if len(fp) > 2 else np.eye(2)
    narrow = np.linalg.eigh(cov)[1][:, 0]
    sides = np.roll(fp, -1, axis=0) - fp
    across = [np.array([-d[1], d[0]]) / np.linalg.norm(d) for d in sides if np.linalg.norm(d) >= EDGE_AXIS_MIN_M]
    across.sort(key=lambda c: float(np.ptp(fp @ c)))
    axes: list[np.ndarray] = []
    for c in [*across, *(_rot(narrow, turn) for turn in GRASP_TURNS_DEG)]:
        if all(abs(float(c @ a)) < SAME_AXIS_COS for a in axes):
            axes.append(c)
    return axes


def grasp_candidates(obj, ctx: ActionContext):
    """(closing axis, centre xy, width) for every closing axis whose contacts are antipodal and fit the stroke."""
    fp = obj.footprint
    half_pad = ctx.gripper.finger.width / 2
    for c in closing_axes(fp):
        x = np.array([-c[1], c[0]])
        proj = fp @ c
        width = float(proj.max() - proj.min())
        if width + ctx.declutter.grasp_margin_m > min(ctx.declutter.grasp_max_width_m, ctx.gripper.stroke_m):
            continue
        mid_c = 0.5 * (proj.max() + proj.min())
        # Contact regions: footprint within CONTACT_BAND_M of each extreme, as x-intervals.
        plus = _contact_interval(fp, proj >= proj.max() - CONTACT_BAND_M, x)
        minus = _contact_interval(fp, proj <= proj.min() + CONTACT_BAND_M, x)
        lo, hi = max(plus[0], minus[0]), min(plus[1], minus[1])
        if hi - lo < -2 * half_pad * 0.5:  # no closing line meets both contacts under the pads
            continue
        yield c, c * mid_c + x * 0.5 * (lo + hi), width


def _body_clear_tip_z(centre, c, others, ctx: ActionContext) -> float:
    """Lowest fingertip height (m) that keeps the gripper body (finger length above the tips, body_size_xy_m
    wide, its y along the closing axis ``c``) above every neighbour under it, with two finger margins
    (``obstacle_boxes`` already adds one to each top)."""
    g = ctx.gripper
    x = np.array([c[1], -c[0]])  # the gripper's x with its z pointing down (gripper_down)
    half_x, half_c = g.body_size_xy_m[0] / 2 + FINGER_MARGIN_M, g.body_size_xy_m[1] / 2 + FINGER_MARGIN_M
    floor = 0.0
    for o in others:
        if not len(o.points) or not np.isfinite(o.height_m):
            continue
        d = o.points[:, :2] - centre
        if np.any((np.abs(d @ x) <= half_x) & (np.abs(d @ c) <= half_c)):
            floor = max(floor, o.height_m + 2 * FINGER_MARGIN_M - g.finger.length)
    return floor


def _closing_clear(clutter: np.ndarray, centre, c, width: float, open_w: float, tip_z: float, g) -> bool:
    """No seen point of another object in either finger's path, from where it comes down (``open_w``
    open) to the object's edge (``width`` along ``c``), above ``tip_z`` (less a finger margin)."""
    x = np.array([-c[1], c[0]])
    outer, inner = open_w / 2 + g.finger.thickness, width / 2
    for side in (1.0, -1.0):
        mid = centre + side * c * 0.5 * (outer + inner)
        if _points_in_finger(clutter, mid, x, c, g.finger.width / 2 + FINGER_MARGIN_M,
                             0.5 * (outer - inner) + FINGER_MARGIN_M, tip_z - FINGER_MARGIN_M):
            return False
    return True


def _contact_interval(fp: np.ndarray, band: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(min, max) along ``x`` of the footprint vertices in a contact band."""
    along = fp[band] @ x
    return float(along.min()), float(along.max())


def plan_grasp(obj, others, ctx: ActionContext, target=None) -> tuple[ActionPlan | None, str]:
    """A checked top-down antipodal grasp of ``obj`` and its carry to the drop zone, or (None, why not).

    ``target`` (the target's observation, or None) matters when ``obj`` is seen covering it: the
    fingertips then stay above the object's seen bottom (``support_floor``)."""
    cfg, g = ctx.declutter, ctx.gripper
    if not np.isfinite(obj.height_m):
        return None, f"{obj.name}: its height is unknown (no depth), a grasp cannot be placed"
    top = obj.height_m
    nominal_tip_z = max(top - min(cfg.grasp_depth_m, 0.7 * top), MIN_TIP_Z_M)
    highest_tip_z = top - min(MIN_GRIP_M, 0.7 * top)
    lying = support_floor(obj, others, target, cfg)
    base_z = 0.0  # what the object stands on: a carried object reaches at most this far below its grasp
    beside_tip_z = None  # a pinch whose fingers close beside what the object lies on: its own floor only
    if lying is not None:
        floor, pinch, base_z, own = lying
        if pinch:  # a flat object on another: its edge pinched, never lower, never higher
            highest_tip_z = seen_level(obj)[0] - LID_BITE_M
            beside_tip_z = min(own, seen_level(obj)[0] - LID_PINCH_BITE_M)
            beside_tip_z = beside_tip_z if beside_tip_z < floor else None
        if (min(floor, own) if pinch else floor) > highest_tip_z + 1e-9:
            return None, (f"{obj.name}: lies on another object and shows too little of its own side above it "
                          f"({max(top - floor, 0) * 1000:.0f} mm) to grasp without the fingers reaching what is under it")
        nominal_tip_z = floor
    transit = _transit_tip_z(obj, others)
    max_top = transit - TRANSIT_CLEARANCE_M
    unknown = _unknown_height(others)
    clutter = _other_points(others)
    outlines = _outlines(others, target)
    obstacles = obstacle_boxes(others, ctx)
    why = f"{obj.name}: wider than the {cfg.grasp_max_width_m * 1000:.0f} mm grasp limit along every axis tried"
    for c, centre, width in grasp_candidates(obj, ctx):
        open_w = min(g.stroke_m, width + cfg.grasp_margin_m)
        x = np.array([-c[1], c[0]])
        body_z = _body_clear_tip_z(centre, c, others, ctx)
        tip_z = max(nominal_tip_z, body_z)
        if tip_z > highest_tip_z + 1e-9 and beside_tip_z is not None and max(beside_tip_z, body_z) <= highest_tip_z \
                and _closing_clear(clutter, centre, c, width, open_w, max(beside_tip_z, body_z), g):
            # What it lies on is hidden under it, inside its footprint, and the jaws stop at its edge: fingers
            # that close through seen-free space pinch it under the tops of what it lies on (a 5 mm lid on
            # the target, whose seen top is 3 mm under the lid's, sweeps or pinches nowhere else).
            tip_z = max(beside_tip_z, body_z)
        if tip_z > highest_tip_z + 1e-9:
            why = (f"{obj.name}: the gripper body clears its neighbours only with the fingertips at "
                   f"{tip_z * 1000:.0f} mm, too shallow on a {top * 1000:.0f} mm object")
            continue
        blocked = False
        for side in (1.0, -1.0):
            finger_xy = centre + side * c * (open_w / 2 + g.finger.thickness / 2)
            if _points_in_finger(clutter, finger_xy, x, c, g.finger.width / 2 + FINGER_MARGIN_M,
                                 g.finger.thickness / 2 + FINGER_MARGIN_M, tip_z - FINGER_MARGIN_M):
                blocked = True
            column = _finger_sweep(finger_xy, finger_xy, c, g.finger.thickness / 2, g.finger.width / 2)
            if _over_unknown(column, unknown) or _inside_outline(column, outlines, tip_z):
                blocked = True
        if blocked:
            why = f"{obj.name}: a neighbour stands where a finger must go down"
            continue
        T_grasp = gripper_down([centre[0], centre[1], tip_z], c, ctx)
        T_pre = raised(T_grasp, max(cfg.approach_height_m + top, transit) - tip_z)
        # Lifted straight up until the object, which may reach down to what it stood on, clears everything seen.
        lift_tip_z = max(tip_z + LIFT_M, max_top + CARRY_CLEARANCE_M + tip_z - base_z, transit)
        T_lift = raised(T_grasp, lift_tip_z - tip_z)
        drop_tip = [cfg.drop_zone_xy_m[0], cfg.drop_zone_xy_m[1], lift_tip_z]
        T_drop = gripper_down(drop_tip, c, ctx)
        ok, why_not = reachable([T_pre, T_grasp, T_lift, T_drop], ctx, obstacles, [False, True, True, False])
        if not ok:
            why = f"{obj.name}: grasp {why_not}"
            continue
        # A shallow pinch of a flat edge closes lightly: harder, the pads sink in deeper than the edge.
        shallow = lying is not None and lying[1] and seen_level(obj)[0] - tip_z < LID_GRIP_M - 1e-9
        force = cfg.pinch_force_n if shallow else cfg.grasp_force_n
        steps = [Step("gripper", "open", width_m=open_w), Step("move", "pre-grasp", T_pre),
                 Step("move", "descend", T_grasp, linear=True, guarded=True),
                 Step("gripper", "close", width_m=0.0, force_n=force),
                 Step("move", "lift", T_lift, linear=True), Step("move", "carry", T_drop),
                 Step("gripper", "release", width_m=open_w)]
        return ActionPlan("grasp", obj.name, steps, {"width_m": width, "open_m": open_w,
                                                     "closing_axis_xy": c.tolist(), "tip_z_m": tip_z,
                                                     "force_n": force}), ""
    return None, why


def plan_push(obj, others, target, ctx: ActionContext) -> tuple[ActionPlan | None, str]:
    """A checked straight push of ``obj`` away from ``target``, or (None, why not)."""
    cfg, g = ctx.declutter, ctx.gripper
    fp = obj.footprint
    centre = fp.mean(axis=0)
    away = centre - (target.footprint.mean(axis=0) if target is not None else np.zeros(2))
    away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-6 else np.array([1.0, 0.0])
    top = obj.height_m if np.isfinite(obj.height_m) else cfg.push_height_m
    tip_z = max(min(cfg.push_height_m, 0.6 * top), MIN_TIP_Z_M)
    # On the target: over its footprint, or seen covering it (the target's seen footprint may be a sliver).
    on_target = target is not None and (getattr(obj, "covers_target", False) or (
        intersection_area(fp, target.footprint) >= cfg.min_overlap_area_m2
        and not (np.isfinite(target.height_m) and top <= target.height_m + cfg.overlap_height_margin_m)))
    if on_target:  # it lies on the target: sweep it off under its own seen surface, above the target's top
        if not np.isfinite(obj.height_m):
            return None, f"{obj.name}: lies on the target and its height is unknown (no depth): it cannot be swept off"
        level, share = seen_level(obj)
        if share < FLAT_MIN_SHARE:
            return None, (f"{obj.name}: lies on the target and is not flat (only {share:.0%} of its seen surface "
                          f"at one level): a sweep would pass through what is hidden under it")
        floor = target.height_m + FINGER_MARGIN_M if np.isfinite(target.height_m) else -np.inf
        tip_z = level - LID_BITE_M  # into its side, above its hidden underside for 4 mm and more
        if tip_z < floor:
            return None, (f"{obj.name}: lies on the target with no room above the target's top to push it off "
                          f"(needs {(FINGER_MARGIN_M + LID_BITE_M) * 1000:.0f} mm above it)")
    clutter = _other_points(others)
    obstacles = obstacle_boxes(others, ctx)
    transit = _transit_tip_z(obj, others)
    half_finger = g.finger.thickness  # closed: two fingers back to back along the push
    half_x, half_y = ctx.table_size_xy[0] / 2 - TABLE_MARGIN_M, ctx.table_size_xy[1] / 2 - TABLE_MARGIN_M
    why = f"{obj.name}: no push direction keeps it clear of the target and on the table"
    for turn in PUSH_TURNS_DEG:
        d = _rot(away, turn)
        back = float(np.min((fp - centre) @ d))
        start_xy = centre + d * (back - half_finger - PUSH_STANDOFF_M)
        distance = cfg.push_distance_m
        if on_target:  # off the target's far side and beyond its own (the hidden target lies under it) with
            # the finger clearance to spare, so no proximity edge is left
            far = max(float(np.max(target.footprint @ d)), float(np.max(fp @ d)))
            distance = max(distance, far - float(np.min(fp @ d)) + cfg.finger_clearance_m + TARGET_CLEARANCE_M)
        end_xy = start_xy + d * (distance + PUSH_STANDOFF_M)
        moved = fp + d * distance
        swept = convex_footprint(np.vstack([fp, moved]))
        if target is not None and not _moves_clear(fp, moved, swept, target.footprint, on_target):
            continue
        if np.any(np.abs(moved[:, 0]) > half_x) or np.any(np.abs(moved[:, 1]) > half_y):
            why = f"{obj.name}: a push would take it off the table"
            continue
        x = np.array([-d[1], d[0]])
        if _points_in_finger(clutter, start_xy, x, d, g.finger.width / 2 + FINGER_MARGIN_M,
                             half_finger + FINGER_MARGIN_M, tip_z - FINGER_MARGIN_M):
            why = f"{obj.name}: a neighbour stands where the fingers must come down behind it"
            continue
        beside = [o for o in others if not (on_target and o is target)]
        if _over_unknown(_finger_sweep(start_xy, end_xy, d, half_finger, g.finger.width / 2), _unknown_height(beside)):
            why = f"{obj.name}: the fingers would pass over an object of unknown height (no depth)"
            continue
        if target is not None and not on_target and contains(target.footprint, end_xy).any():
            continue
        sweep = _finger_sweep(start_xy, end_xy, d, half_finger + FINGER_MARGIN_M, g.finger.width / 2 + FINGER_MARGIN_M)
        if target is not None and not on_target and polygon_distance(sweep, target.footprint) < TARGET_CLEARANCE_M:
            why = f"{obj.name}: the fingers would pass within {TARGET_CLEARANCE_M * 1000:.0f} mm of the target"
            continue
        T_start = gripper_down([start_xy[0], start_xy[1], tip_z], d, ctx)
        T_end = gripper_down([end_xy[0], end_xy[1], tip_z], d, ctx)
        T_above = raised(T_start, max(cfg.approach_height_m + top, transit) - tip_z)
        T_retract = raised(T_end, max(cfg.approach_height_m, transit - tip_z))
        ok, why_not = reachable([T_above, T_start, T_end, T_retract], ctx, obstacles, [False, True, True, True])
        if not ok:
            why = f"{obj.name}: push {why_not}"
            continue
        steps = [Step("gripper", "close", width_m=0.0), Step("move", "above start", T_above),
                 Step("move", "descend", T_start, linear=True, guarded=True),
                 Step("move", "sweep", T_end, linear=True, guarded=True),
                 Step("move", "retract", T_retract, linear=True)]
        return ActionPlan("push", obj.name, steps, {"direction_xy": d.tolist(), "distance_m": distance,
                                                    "tip_z_m": tip_z}), ""
    return None, why


def _moves_clear(fp, moved, swept, target_fp, on_target: bool) -> bool:
    """The pushed object ends ``TARGET_CLEARANCE_M`` from the target and never comes closer on the way
    (a lid slides over the target's top and drops beside it: only its end counts)."""
    if polygon_distance(moved, target_fp) < TARGET_CLEARANCE_M:
        return False
    if on_target:
        return True
    now = polygon_distance(fp, target_fp)
    return polygon_distance(swept, target_fp) >= min(now, TARGET_CLEARANCE_M) - 1e-4


def plan_removal(obj, others, target, ctx: ActionContext, *, prefer: str = "grasp",
                 spent: tuple[str, ...] = ()) -> tuple[ActionPlan | None, str]:
    """The preferred action on ``obj`` when it checks out, else the other; (None, both reasons) if neither.
    ``spent``: kinds not to try again (they failed on it often enough)."""
    order = ("grasp", "push") if prefer == "grasp" else ("push", "grasp")
    reasons = [f"{obj.name}: {kind} failed {RETRIES_PER_KIND} times there already" for kind in order if kind in spent]
    for kind in (k for k in order if k not in spent):
        plan, why = plan_grasp(obj, others, ctx, target) if kind == "grasp" else plan_push(obj, others, target, ctx)
        if plan is not None:
            return plan, ""
        reasons.append(why)
    return None, "; ".join(reasons)
