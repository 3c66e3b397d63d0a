"""Planning helpers of the in situ calibration: which views and touches, and where the object is.

Pure functions on candidates from ``planning.views`` / ``planning.touches`` and on point
clouds (world frame, m):
- ``object_points``: the object in one view (camera frame): above the view's own table
  plane (``support_plane``), near where the object was expected;
- ``spread``: farthest-first selection, so that a few views or touches cover the object;
- ``surface_points``: taxel contacts moved back out of the object by the skin's compression;
- ``seen_surface``: the object as the survey saw it, its top carried down its outline;
  ``localise``: that surface moved to where the first touches found it.
"""

import numpy as np
from scipy.ndimage import binary_closing, binary_fill_holes
from scipy.spatial import cKDTree

from calibration.support_plane import above_support
from core.clusters import euclidean_clusters
from core.transforms import apply, invert

def object_points(points_camera: np.ndarray, T_world_camera: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  clearance_m: float, rng: np.random.Generator) -> np.ndarray:
    """Mask of the view's points above its table plane and inside the world box ``[lo, hi]`` (through the given pose)."""
    if not len(points_camera):
        return np.zeros(0, bool)
    world = apply(T_world_camera, points_camera)
    inside = np.all((world >= lo) & (world <= hi), axis=1)
    return above_support(points_camera, clearance_m, rng) & inside


OBJECT_LINK_M = 0.01  # object points chain within this (m); the table's stray returns lie apart


def main_cluster(points_world: np.ndarray) -> np.ndarray:
    """Mask of the largest Euclidean cluster of ``points_world``: the object, without the stray table
    returns that pass a view's plane cut (depth-noise tails and edge pixels, scattered over the
    whole search box: the survey's 2722 object points of one box spanned 30 x 30 cm with them)."""
    return euclidean_clusters(points_world, OBJECT_LINK_M, 1) == 0


def region(points_world: np.ndarray, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (lo, hi) around the points grown by ``margin_m``, bounded below by the table top."""
    lo, hi = points_world.min(axis=0) - margin_m, points_world.max(axis=0) + margin_m
    lo[2] = max(lo[2], 0.0)
    return lo, hi


def spread(features: np.ndarray, k: int, taken: np.ndarray | None = None) -> list[int]:
    """Indices of ``k`` rows of ``features`` chosen farthest-first (from ``taken`` rows, else from row 0)."""
    features = np.asarray(features, float)
    if not len(features) or k <= 0:
        return []
    d = np.full(len(features), np.inf)
    chosen = []
    if taken is not None and len(taken):
        for f in np.atleast_2d(taken):
            d = np.minimum(d, np.linalg.norm(features - f, axis=1))
    else:
        chosen.append(0)
        d = np.linalg.norm(features - features[0], axis=1)
    while len(chosen) < min(k, len(features)):
        i = int(np.argmax(d))
        if not np.isfinite(d[i]) or d[i] <= 0 and chosen:
            break
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(features - features[i], axis=1))
    return chosen


def touch_features(candidates, meets_m, centre: np.ndarray, size_m: float) -> np.ndarray:
    """One row per touch candidate: its approach direction and where it is predicted to meet the object
    (``meets_m`` along its line; relative to ``centre``, scaled by the object's ``size_m``), so that
    touches spread over directions and over the surface (a flat top's touches share one direction)."""
    rows = []
    for t, m in zip(candidates, meets_m):
        point = np.asarray(t.start, float) + m * np.asarray(t.direction, float)
        rows.append(np.concatenate([t.direction, (point - centre) / max(size_m, 1e-3)]))
    return np.array(rows).reshape(-1, 6)


def surface_points(points: np.ndarray, finger_normals: np.ndarray, forces_n: np.ndarray,
                   stiffness_n_per_m: float) -> np.ndarray:
    """Contact points moved back along the finger normal (out of the object) by force / stiffness."""
    return points - finger_normals * (np.asarray(forces_n, float) / stiffness_n_per_m)[:, None]


def in_view(T_world_camera: np.ndarray, point_world: np.ndarray, K: np.ndarray, size: tuple[int, int],
            margin: float = 0.15) -> bool:
    """True when the point projects inside the image, ``margin`` (share of the size) away from its border."""
    p = apply(invert(T_world_camera), np.asarray(point_world, float)[None])[0]
    if p[2] <= 0:
        return False
    u, v = K[0, 0] * p[0] / p[2] + K[0, 2], K[1, 1] * p[1] / p[2] + K[1, 2]
    w, h = size
    return margin * w <= u <= (1 - margin) * w and margin * h <= v <= (1 - margin) * h


SOLID_PITCH_M = 0.002  # the seen top carried down as points this far apart (m)


TOP_CLOSING_CELLS = 3  # the seen top's cells closed over gaps this wide: the camera's returns lie ~2 mm apart


def _top_grid(top_points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(returns, closed, lo): the seen top's cells at ``SOLID_PITCH_M`` that hold returns, the same
    closed over the gaps between returns, and the grid's lowest cell."""
    raw = np.round(top_points[:, :2] / SOLID_PITCH_M).astype(np.int64)
    lo = raw.min(axis=0) - 2 * TOP_CLOSING_CELLS
    grid = np.zeros(tuple(raw.max(axis=0) - lo + 2 * TOP_CLOSING_CELLS + 1), bool)
    grid[tuple((raw - lo).T)] = True
    return grid, binary_closing(grid, np.ones((TOP_CLOSING_CELLS, TOP_CLOSING_CELLS), bool)), lo


def _top_cells(top_points: np.ndarray) -> np.ndarray:
    """(K,2) integer cells of the seen top, its gaps between returns and its holes (dropout, a mug's
    opening) filled: an empty cell inside the top is not an edge of it."""
    _, closed, lo = _top_grid(top_points)
    return np.argwhere(binary_fill_holes(closed)) + lo


def top_cover(top_points: np.ndarray) -> float:
    """The share of the seen top's cells, closed over the gaps between returns (not its holes: a mug's
    rim is a ring), that its returns land in: an opaque top's returns fill most of them (0.76-0.89
    on the simulated box, mugs and spray bottle), glass's scattered returns (background through
    it, mixed pixels) far fewer (0.38)."""
    if not len(top_points):
        return 0.0
    returns, closed, _ = _top_grid(top_points)
    return float(returns.sum() / closed.sum())


def _levels(top_points: np.ndarray, floor_z: float) -> np.ndarray:
    return np.arange(floor_z, float(top_points[:, 2].max()), SOLID_PITCH_M)


def seen_surface(top_points: np.ndarray, floor_z: float) -> tuple[np.ndarray, np.ndarray]:
    """The seen top and the walls under its outline (world, m), and their outward unit normals
    (+z on the top, horizontal on the walls): the surface the touches can meet, to ``localise`` it."""
    cells = _top_cells(top_points)
    present = {tuple(c) for c in cells}
    edge = np.array([any((c[0] + dx, c[1] + dy) not in present for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)))
                     for c in cells], bool)
    rim = cells[edge]
    normals_xy = _rim_normals(rim, present)
    levels = _levels(top_points, floor_z)
    walls = np.column_stack([np.repeat(rim * SOLID_PITCH_M, len(levels), axis=0), np.tile(levels, len(rim))])
    wall_normals = np.column_stack([np.repeat(normals_xy, len(levels), axis=0), np.zeros(len(walls))])
    top_normals = np.tile([0.0, 0.0, 1.0], (len(top_points), 1))
    return np.vstack([top_points, walls]), np.vstack([top_normals, wall_normals])


def _rim_normals(rim: np.ndarray, present: set, radius_cells: float = 3.0) -> np.ndarray:
    """Outward horizontal unit normals of the outline's cells (their neighbours' line, turned to the
    side where the top is not)."""
    if not len(rim):
        return np.zeros((0, 2))
    tree = cKDTree(rim)
    normals = np.zeros((len(rim), 2))
    for k, nb in enumerate(tree.query_ball_point(rim, radius_cells)):
        pts = rim[nb] - rim[nb].mean(axis=0)
        n = np.linalg.eigh(pts.T @ pts)[1][:, 0] if len(nb) >= 3 else np.array([1.0, 0.0])
        probe = np.round(rim[k] + 2 * n).astype(np.int64)
        normals[k] = -n if tuple(probe) in present else n
    return normals


def localise(surface: np.ndarray, normals: np.ndarray, tactile: np.ndarray, facing: np.ndarray, *,
             iterations: int = 20, trim_m: float = 0.04, turn: bool = True) -> tuple[np.ndarray, float]:
    """The rigid move (world frame: a turn about z, a shift) that puts the seen ``surface`` where the
    touches found it, and the RMS (m) of the matched contacts' point-to-plane residuals after it.
    ``facing`` (N,3): per contact, the outward normal the touch expects there (against its
    approach); a contact matches only surface that faces that way (cos > 0.7), or a side contact
    near a corner pulls on the neighbouring wall.

    Contacts matched to a wall move it across and turn it (point-to-plane along the wall's
    normal); contacts on the top only raise or lower it (a contact on a flat top says nothing of
    where the top lies sideways). Matches farther than three times the median (at most ``trim_m``,
    the largest offset looked for) are not used: parts of the object the camera did not see.
    ``turn=False``: the shift alone."""
    C = np.eye(4)
    wall_normal = np.abs(normals[:, 2]) < 0.5
    rms = float("nan")
    for _ in range(iterations):
        moved, turned = apply(C, surface), normals @ C[:3, :3].T
        d, idx = _facing_match(moved, turned, tactile, facing)
        if not np.isfinite(d).any():
            return C, float("nan")
        keep = np.isfinite(d) & (d <= min(trim_m, max(3 * float(np.median(d[np.isfinite(d)])), 0.002)))
        p, n, q = moved[idx[keep]], turned[idx[keep]], tactile[keep]
        r = np.einsum("ij,ij->i", n, q - p)  # how far each contact lies out along the surface's normal
        wall = wall_normal[idx[keep]]
        step = np.eye(4)
        if wall.sum() >= 3:  # r = n . (turn(p) + t - q): d/dtheta = n . (z x p), d/dt = n_xy
            J = np.column_stack([n[wall, 1] * p[wall, 0] - n[wall, 0] * p[wall, 1], n[wall, 0], n[wall, 1]])
            if turn:
                theta, tx, ty = np.linalg.lstsq(J, r[wall], rcond=None)[0]
            else:
                theta, (tx, ty) = 0.0, np.linalg.lstsq(J[:, 1:], r[wall], rcond=None)[0]
            c, s_ = np.cos(theta), np.sin(theta)
            step[:2, :2], step[:2, 3] = [[c, -s_], [s_, c]], [tx, ty]
        if (~wall).any():
            step[2, 3] = float(np.mean(r[~wall]))
        C = step @ C
        rms = float(np.sqrt(np.mean(r ** 2))) if len(r) else float("nan")
        if np.linalg.norm(step[:3, 3]) < 1e-6 and abs(np.arctan2(step[1, 0], step[0, 0])) < 1e-6:
            break
    return C, rms


def _facing_match(surface: np.ndarray, normals: np.ndarray, points: np.ndarray, facing: np.ndarray, k: int = 8):
    """Per point, its nearest surface point whose normal faces ``facing`` (cos > 0.7), searched among the
    surface points of each direction bin (the top, eight wall azimuths) near enough to it; inf if none."""
    bins = _direction_bins(normals)
    wanted = _direction_bins(facing)
    best_d, best_i = np.full(len(points), np.inf), np.zeros(len(points), np.int64)
    for b in np.unique(bins):
        members = np.flatnonzero(bins == b)
        near = _bins_near(wanted, b)
        if not near.any():
            continue
        tree = cKDTree(surface[members])
        kk = min(k, len(members))
        d, j = tree.query(points[near], k=kk)
        d, j = d.reshape(near.sum(), kk), members[j.reshape(near.sum(), kk)]
        ok = np.einsum("nkj,nj->nk", normals[j], facing[near]) > 0.7
        d = np.where(ok, d, np.inf)
        pick = np.argmin(d, axis=1)
        rows = np.arange(len(d))
        better = d[rows, pick] < best_d[near]
        sel = np.flatnonzero(near)[better]
        best_d[sel], best_i[sel] = d[rows, pick][better], j[rows, pick][better]
    return best_d, best_i


def _direction_bins(directions: np.ndarray) -> np.ndarray:
    """0: up, 1: down, 2-9: eight horizontal azimuths of 45 deg."""
    directions = np.atleast_2d(directions)
    az = np.floor((np.arctan2(directions[:, 1], directions[:, 0]) + np.pi) / (np.pi / 4) + 0.5).astype(np.int64) % 8
    return np.where(directions[:, 2] > 0.7, 0, np.where(directions[:, 2] < -0.7, 1, 2 + az))


def _bins_near(wanted: np.ndarray, b: int) -> np.ndarray:
    """Which wanted bins may hold a direction within 46 deg of a direction in bin ``b``."""
    if b < 2:  # up or down: only the same
        return wanted == b
    return (wanted >= 2) & (np.abs((wanted - b + 4) % 8 - 4) <= 1)  # the same azimuth or a neighbour
