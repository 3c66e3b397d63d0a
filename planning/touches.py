"""Next-best-touch candidates: approach lines onto the target's region for each tactile pad.

The seed's touch grid: horizontal lines towards the region's vertical axis every
``grid_m`` in height and about ``grid_m`` of arc around it, and vertical lines down
onto its top every ``grid_m``, each done by every pad that faces along it (a side
touch by a finger's outer pad, fingers hanging down and the jaws closed; a top
touch by a fingertip pad). A line starts outside the region box, so that the
gripper can descend to it from above, and ends at the axis (side) or just above
the table (top). A candidate is kept when both fingers stay ``clearance_m`` clear
of every other object's points and of the table along the whole path (the descent
and the line), and the UR5 reaches the pose above the start, the start and the
end of the line. The pose above is over the region's top (``clear_rise``), so the
arm's joint-space move there passes over the objects, not through them. World frame, metres; the gripper frame as ``config.hand_geometry``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from config.hand_geometry import T_gripper_finger, finger_box, pad_taxels
from config.schema import GripperConfig, PadLayout, TactileSensorConfig
from core.errors import LimitViolation
from core.transforms import apply, invert, make_T
from planning.collision import table_box

PATH_STEP_M = 0.005  # finger boxes are checked every 5 mm along a path


@dataclass(frozen=True)
class PadSpec:
    """A pad in the gripper frame at a fixed jaw opening: its centre, outward normal and area samples."""

    sensor: str
    pad: str
    face: str
    centre: np.ndarray  # (3,) m
    normal: np.ndarray  # (3,) unit, out of the pad
    samples: np.ndarray  # (P,3) over the pad's area, about one per voxel
    bare: np.ndarray  # (Q,3) over the rest of the same finger face: it meets things but feels nothing


@dataclass(frozen=True)
class TouchCandidate:
    """One approach line for one pad, with the UR5 joints that reach it."""

    sensor: str
    pad: str
    kind: str  # "side" or "top"
    start: np.ndarray  # (3,) pad centre at the start of the line (world)
    direction: np.ndarray  # (3,) unit approach direction (world)
    max_travel_m: float
    T_world_gripper_start: np.ndarray
    pad_points: np.ndarray  # (P,3) pad samples at the start (world)
    bare_points: np.ndarray  # (Q,3) the face's samples off the pad at the start (world)
    q_above: np.ndarray
    q_start: np.ndarray


def pad_specs(gripper: GripperConfig, sensors: list[TactileSensorConfig], opening_m: float,
              sample_pitch_m: float) -> list[PadSpec]:
    """The outer and tip pads of every sensor (the faces a closed gripper can touch with)."""
    specs = []
    for sensor in sensors:
        T_gf = T_gripper_finger(gripper, sensor.finger, opening_m)
        for pad in sensor.pads:
            if pad.face == "inner":
                continue
            taxels, normals = pad_taxels(pad, gripper.finger)
            dense = _densified(pad, sample_pitch_m)
            samples, _ = pad_taxels(dense, gripper.finger)
            bare = apply(T_gf, bare_face(pad, gripper.finger, sample_pitch_m))
            if pad.face == "tip":  # the other finger's tip comes down beside it, felt by nothing
                other = "right" if sensor.finger == "left" else "left"
                bare = np.vstack([bare, apply(T_gripper_finger(gripper, other, opening_m),
                                              tip_face(gripper.finger, sample_pitch_m))])
            specs.append(PadSpec(sensor.name, pad.name, pad.face, apply(T_gf, taxels.mean(axis=0)[None])[0],
                                 T_gf[:3, :3] @ normals[0], apply(T_gf, samples), bare))
    return specs


def bare_face(pad: PadLayout, finger, pitch_m: float) -> np.ndarray:
    """(Q,3) samples (finger frame) of the pad's finger face off the pad: its ends and the strips beside it.

    A side touch's finger hangs 6.5 cm long with a 2.8 cm pad in its middle: on a bottle's
    shoulder its bare lower end meets the wider body first and pushes it over unfelt. The
    strips beside the pad (the 32 mm finger carries a 19 mm XELA pad) meet a mug's handle or
    a neighbouring edge first just as well; on a convex surface the pad's middle meets it
    first, so they cost nothing there."""
    half_w, half_l = finger.width / 2, finger.length / 2
    if pad.face == "tip":  # rows along the width (x), cols across the thickness (y), at z = length / 2
        tip = tip_face(finger, pitch_m)
        return tip[np.abs(tip[:, 0] - pad.centre_offset_m[0]) > pad.rows * pad.pitch_m / 2]
    x = np.arange(-half_w, half_w + 1e-9, pitch_m)
    z = np.arange(-half_l, half_l + 1e-9, pitch_m)
    X, Z = np.meshgrid(x, z, indexing="ij")
    off = ((np.abs(Z - pad.centre_offset_m[0]) > pad.rows * pad.pitch_m / 2)
           | (np.abs(X - pad.centre_offset_m[1]) > pad.cols * pad.pitch_m / 2))
    y = 0.0 if pad.face == "inner" else -finger.thickness
    return np.column_stack([X[off], np.full(off.sum(), y), Z[off]])


def tip_face(finger, pitch_m: float) -> np.ndarray:
    """(Q,3) samples (finger frame) over a whole fingertip face."""
    a = np.arange(-finger.width / 2, finger.width / 2 + 1e-9, pitch_m)
    b = np.arange(-finger.thickness, 1e-9, pitch_m)
    A, B = np.meshgrid(a, b, indexing="ij")
    return np.column_stack([A.ravel(), B.ravel(), np.full(A.size, finger.length / 2)])


def _densified(pad: PadLayout, pitch_m: float) -> PadLayout:
    """The same pad area covered by samples at most ``pitch_m`` apart."""
    rows = max(1, int(np.ceil(pad.rows * pad.pitch_m / pitch_m)))
    cols = max(1, int(np.ceil(pad.cols * pad.pitch_m / pitch_m)))
    pitch = min(pad.rows * pad.pitch_m / rows, pad.cols * pad.pitch_m / cols)
    return pad.model_copy(update={"rows": rows, "cols": cols, "pitch_m": pitch})


def bare_first(grid, touch, *, occupied_p: float = 0.5, p_flat=None) -> bool:
    """True when the finger's bare ends would meet a likely-occupied cell (P >= ``occupied_p``) before
    its pad meets one (or when the pad meets none): the touch would push the target unfelt, e.g.
    3 cm above a contact the lower bare end finds that contact while the pad is over a narrowing."""
    if not len(touch.bare_points):
        return False
    bare = grid.distance_to(touch.bare_points, touch.direction, touch.max_travel_m, occupied_p, p_flat).min()
    if not np.isfinite(bare):
        return False
    pad = grid.distance_to(touch.pad_points, touch.direction, touch.max_travel_m, occupied_p, p_flat).min()
    return bool(np.isfinite(bare) and bare < pad - grid.voxel)


def first_meetings(touch, solid_points: np.ndarray, pitch_m: float, *, shift_m=(0.0, 0.0),
                   nth: int = 3) -> tuple[float, float]:
    """(pad, bare): the travel (m) along the touch's line at which its pad, and the bare rest of its
    face, first meet ``solid_points`` (world; a known solid's surface or inside); inf for none met.

    Exact for the flat finger faces (no voxels): a point meets the face sample whose ``pitch_m``
    square it falls in, seen along the line, at the travel between the two. ``shift_m``: the
    solid moved across the line by this much (m, along two axes square to it), to ask how far a
    seen outline may be off. The ``nth`` nearest point of each, not the nearest: a seen wall's
    depth noise puts a few in front of it."""
    solid = np.asarray(solid_points, float)
    if not len(solid) or not len(touch.pad_points):
        return np.inf, np.inf
    d = np.asarray(touch.direction, float) / np.linalg.norm(touch.direction)
    e1 = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.cross(d, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    across = np.column_stack([e1, np.cross(d, e1)])
    uv, depth = solid @ across + np.asarray(shift_m, float), solid @ d

    def nearest(samples) -> float:
        if not len(samples):
            return np.inf
        dist, idx = cKDTree(samples @ across).query(uv, p=np.inf, distance_upper_bound=pitch_m / 2 + 1e-9)
        met = np.isfinite(dist)
        travel = depth[met] - samples[idx[met]] @ d
        travel = travel[travel >= 0.0]
        if not len(travel):
            return np.inf
        k = min(nth, len(travel)) - 1
        return float(np.partition(travel, k)[k])

    return nearest(touch.pad_points), nearest(touch.bare_points)


def gripper_pose(pad: PadSpec, start: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """T_world_gripper putting the pad's centre at ``start`` with its normal along ``direction``."""
    down = np.array([0.0, 0.0, -1.0])
    if pad.face == "tip":  # fingers point along the approach; jaws across the radial direction
        z = direction
        x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
    else:  # fingers hang down; the outer face (gripper +-y) looks along the approach
        y = direction * np.sign(pad.normal[1])
        R = np.column_stack([np.cross(y, down), y, down])
    return make_T(R, start - R @ pad.centre)


def approach_lines(lo, hi, grid_m: float, standoff_m: float, min_height_m: float, axis_xy=None):
    """(kind, start, direction, travel) of the seed's touch grid around the region box ``[lo, hi]``.

    Side lines aim at the vertical axis through ``axis_xy`` (the target's seen body; default the box
    centre): a mug's handle moves its box centre 15 mm off the body's axis, and a line aimed off the
    axis of a round body meets it under the finger's bare edge, not the pad, and slides it away."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    axis = 0.5 * (lo + hi)
    if axis_xy is not None:
        axis[:2] = axis_xy
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    start_radius = float(np.linalg.norm(corners - axis[:2], axis=1).max()) + standoff_m
    mean_radius = 0.25 * ((hi - lo)[0] + (hi - lo)[1])
    n_az = max(8, int(round(2 * np.pi * mean_radius / grid_m)))
    lines = []
    for z in np.arange(max(lo[2] + grid_m / 2, min_height_m), hi[2], grid_m):
        for az in np.linspace(-np.pi, np.pi, n_az, endpoint=False):
            out = np.array([np.cos(az), np.sin(az), 0.0])
            lines.append(("side", np.array([axis[0], axis[1], z]) + start_radius * out, -out, start_radius))
    xs, ys = (np.arange(lo[a] + grid_m / 2, hi[a], grid_m) for a in (0, 1))
    for x in xs:
        for y in ys:
            top = hi[2] + standoff_m
            lines.append(("top", np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), top - lo[2] - min_height_m))
    return lines


def touch_candidates(lo, hi, pads: list[PadSpec], *, gripper: GripperConfig, opening_m: float, model,
                     T_world_base: np.ndarray, T_tool0_gripper: np.ndarray, q_seed: np.ndarray,
                     obstacle_points: np.ndarray, clearance_m: float, grid_m: float, standoff_m: float,
                     rise_m: float = 0.12, envelope=None, axis_xy=None) -> list[TouchCandidate]:
    """Every grid line x pad that is clear of the other objects and the table and reachable by the UR5.
    ``axis_xy``: where side lines aim (``approach_lines``).

    ``envelope`` (the arm's ``planning.envelope.Envelope``): when given, the arm's whole body at the
    pose above, the start and the end must pass it too, so the safety envelope never refuses a
    candidate the planner kept (its floor slab and obstacles are stricter than the bare table).
    """
    fingers = _FingerBoxes(gripper, opening_m, clearance_m, obstacle_points)
    T_base_world, to_tool0 = invert(T_world_base), invert(T_tool0_gripper)
    table = (table_box(top_z_m=0.0).expressed_in(T_base_world),)
    min_height = gripper.finger.length / 2 + clearance_m + PATH_STEP_M
    kept = []
    for kind, start, direction, travel in approach_lines(lo, hi, grid_m, standoff_m, min_height, axis_xy):
        for pad in pads:
            if (kind == "top") != (pad.face == "tip"):
                continue
            T_start = gripper_pose(pad, start, direction)
            rise = max(rise_m, clear_rise(hi, start, gripper, clearance_m))
            path = _straight(T_start, np.array([0.0, 0.0, 1.0]), rise) + _straight(T_start, direction, travel)
            if not fingers.clear(path):
                continue
            above = make_T(T_start[:3, :3], T_start[:3, 3] + [0.0, 0.0, rise])
            end = make_T(T_start[:3, :3], T_start[:3, 3] + direction * travel)
            q = _reach(model, [T_base_world @ T @ to_tool0 for T in (above, T_start, end)], q_seed)
            if q is None or model.in_collision(q[1], table) or not _body_clear(envelope, q):
                continue
            kept.append(TouchCandidate(pad.sensor, pad.pad, kind, start, direction, float(travel), T_start,
                                       apply(T_start, pad.samples), apply(T_start, pad.bare), q[0], q[1]))
    return kept


def clear_rise(hi, start, gripper: GripperConfig, clearance_m: float) -> float:
    """How far (m) above a line's start the fingers hang clear over the region's top ``hi[2]``.

    The arm reaches the pose above in joint space, which nothing checks against the objects:
    from beside the target at mid height that swing tipped a 0.5 kg bottle by 6 degrees before
    the touch began. From over the region's top the gripper only descends vertically (checked)."""
    return float(hi[2] - start[2] + gripper.finger.length + clearance_m)


def _body_clear(envelope, solutions) -> bool:
    if envelope is None:
        return True
    try:
        for q in solutions:
            envelope.check_configuration(q, "touch candidate")
    except LimitViolation:
        return False
    return True


def _straight(T_start: np.ndarray, direction: np.ndarray, length: float) -> list[np.ndarray]:
    steps = np.linspace(0.0, length, max(2, int(np.ceil(length / PATH_STEP_M)) + 1))
    return [make_T(T_start[:3, :3], T_start[:3, 3] + direction * s) for s in steps]


def _reach(model, targets: list[np.ndarray], q_seed: np.ndarray):
    """Joint solutions for consecutive poses, each seeded by the previous; None when one fails."""
    solutions, q = [], q_seed
    for k, T in enumerate(targets):
        result = model.ik(T, q_seed=q, n_seeds=4 if k == 0 else 1)
        if not result.success:
            return None
        q = result.q
        solutions.append(q)
    return solutions


class _FingerBoxes:
    """Both finger bodies (boxes grown by the clearance) against obstacle points and the table top."""

    def __init__(self, gripper: GripperConfig, opening_m: float, clearance_m: float, points: np.ndarray):
        half, centre = finger_box(gripper)
        self.half = half + clearance_m
        self.T_gripper_box = [T_gripper_finger(gripper, f, opening_m) @ make_T(None, centre) for f in ("left", "right")]
        self.corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        self.clearance = clearance_m
        self.points = np.asarray(points, float).reshape(-1, 3)
        self.tree = cKDTree(self.points) if len(self.points) else None
        self.radius = float(np.linalg.norm(self.half))

    def clear(self, path: list[np.ndarray]) -> bool:
        for T_gb in self.T_gripper_box:
            boxes = np.stack([T @ T_gb for T in path])  # (P,4,4) world poses of one finger box
            corners_z = np.einsum("pij,kj->pki", boxes[:, :3, :3], self.corners)[..., 2] + boxes[:, None, 2, 3]
            if corners_z.min() < self.clearance:
                return False
            if self.tree is not None and self._hits(boxes):
                return False
        return True

    def _hits(self, boxes: np.ndarray) -> bool:
        """True when an obstacle point lies inside a grown finger box at any pose (only near pairs tested)."""
        centres = boxes[:, :3, 3]
        near = self.tree.query_ball_point(centres, self.radius)
        counts = np.array([len(n) for n in near])
        if counts.sum() == 0:
            return False
        pose = np.repeat(np.arange(len(boxes)), counts)
        pts = self.points[np.concatenate([np.asarray(n, int) for n in near])]
        local = np.einsum("mji,mj->mi", boxes[pose, :3, :3], pts - centres[pose])  # R^T (p - t)
        return bool(np.any(np.all(np.abs(local) <= self.half, axis=1)))
