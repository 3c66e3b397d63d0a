"""Planning helpers of the in situ calibration: which views and touches, and where the object is.

Pure functions on candidates from ``planning.views`` / ``planning.touches`` and on point
clouds (world frame, m):
- ``object_points``: the object in one view (camera frame): above the view's own table
  plane (``support_plane``), near where the object was expected;
- ``spread``: farthest-first selection, so that a few views or touches cover the object;
- ``surface_points``: taxel contacts moved back out of the object by the skin's compression.
"""

import numpy as np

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
