"""Scene segments around a tracked object: support removal, model subtraction, clustering.

All points are (N,3) in the camera frame (m); ``gravity`` is the unit vector of gravity
in that frame (pointing down).
"""

import numpy as np
from scipy.spatial import cKDTree


SUPPORT_BIN_M = 0.005      # height histogram bin of the support-plane search
SUPPORT_MIN_SHARE = 0.15   # the support plane must hold this share of the cropped points


def crop_sphere(points: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """Mask of points within ``radius`` (m) of ``centre``."""
    return np.einsum("ij,ij->i", points - centre, points - centre) <= radius * radius


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the first) per occupied voxel of edge ``voxel`` (m); keeps density even."""
    if voxel <= 0 or len(points) == 0:
        return points
    ijk = np.floor(points / voxel).astype(np.int64)
    ijk -= ijk.min(axis=0)
    span = ijk.max(axis=0) + 1
    keys = (ijk[:, 0] * span[1] + ijk[:, 1]) * span[2] + ijk[:, 2]  # one int per voxel: a 1-D unique is fast
    _, first = np.unique(keys, return_index=True)
    return points[np.sort(first)]


def above_support(points: np.ndarray, gravity: np.ndarray, margin: float) -> np.ndarray:
    """Mask of points more than ``margin`` (m) above the dominant horizontal support plane.

    The support (table) is the most populated height bin along -gravity; the camera sees
    it from above, so nothing of interest lies below it. When no bin holds
    ``SUPPORT_MIN_SHARE`` of the points no support is in view and every point is kept.
    """
    if len(points) == 0:
        return np.ones(0, bool)
    height = points @ -np.asarray(gravity, float)
    lo = height.min()
    bins = np.floor((height - lo) / SUPPORT_BIN_M).astype(np.int64)
    counts = np.bincount(bins)
    peak = int(np.argmax(counts))
    if counts[peak] < SUPPORT_MIN_SHARE * len(points):
        return np.ones(len(points), bool)
    support = lo + (peak + 1) * SUPPORT_BIN_M  # top of the peak bin
    return height > support + margin


def subtract_model(points: np.ndarray, posed_model: np.ndarray, radius: float) -> np.ndarray:
    """Mask of points farther than ``radius`` (m) from every posed model point (S_sub)."""
    if len(points) == 0:
        return np.ones(0, bool)
    d, _ = cKDTree(posed_model).query(points, distance_upper_bound=radius)
    return ~np.isfinite(d)




def human_segments(points: np.ndarray, segment: np.ndarray, hand_points: np.ndarray | None,
                   max_dist: float) -> set[int]:
    """Ids of the "human" segments: those a hand keypoint lies on (within ``max_dist`` m).

    A lifted keypoint sits on whatever surface its pixel sees. When that is the hand, it
    lies on a hand segment; when the hand is hidden behind the tool it lies on the tool,
    which S_sub no longer holds, and must not name whichever segment is merely nearest
    (a ball in the mug a few cm away): hence the tight bound.
    """
    if hand_points is None or len(hand_points) == 0 or len(points) == 0:
        return set()
    kept = segment >= 0
    if not kept.any():
        return set()
    d, i = cKDTree(points[kept]).query(np.asarray(hand_points, float), distance_upper_bound=max_dist)
    return {int(s) for s in segment[kept][i[np.isfinite(d)]]}
