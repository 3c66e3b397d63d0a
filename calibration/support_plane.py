"""The table under the object, found in each view's own cloud (camera frame).

Through a wrong extrinsic the table top tilts: 3 degrees lift its far side by a
centimetre, so a world-height cut keeps table points as "object". The dominant plane
of the view itself does not depend on the extrinsic: RANSAC on a subsample, then a
least-squares plane through its inliers.
"""

import numpy as np

RANSAC_ITERATIONS = 200
RANSAC_SAMPLE = 4000


def support_plane(points: np.ndarray, threshold_m: float, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """(unit normal n, offset d) of the dominant plane ``n . p + d = 0`` (n towards the origin, i.e. the camera)."""
    sub = points[rng.choice(len(points), size=min(RANSAC_SAMPLE, len(points)), replace=False)]
    best, best_count = None, -1
    for _ in range(RANSAC_ITERATIONS):
        a, b, c = sub[rng.choice(len(sub), 3, replace=False)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-12:
            continue
        n /= np.linalg.norm(n)
        count = int(np.sum(np.abs(sub @ n - n @ a) < threshold_m))
        if count > best_count:
            best, best_count = (n, -n @ a), count
    n, d = best
    inl = sub[np.abs(sub @ n + d) < threshold_m]
    centre = inl.mean(axis=0)
    n = np.linalg.eigh(np.cov((inl - centre).T))[1][:, 0]
    d = -n @ centre
    return (n, d) if d > 0 else (-n, -d)


def above_support(points: np.ndarray, clearance_m: float, rng: np.random.Generator) -> np.ndarray:
    """Mask of the points farther than ``clearance_m`` above the dominant plane, on the camera's side."""
    if len(points) < 3:
        return np.zeros(len(points), bool)
    n, d = support_plane(points, clearance_m / 2, rng)
    return points @ n + d > clearance_m
