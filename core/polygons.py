"""Top-view footprints: convex polygons in the world's xy plane (m).

A footprint is an (N, 2) array of counter-clockwise vertices. Only convex
polygons are needed (convex hulls of object clouds), which keeps intersection
(Sutherland-Hodgman clipping) and distance exact and dependency-free.
"""

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def convex_footprint(xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (K, 2) of points (N, 2); degenerate sets give their extreme points."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) >= 3:
        try:
            return xy[ConvexHull(xy).vertices]  # scipy gives 2-D hulls counter-clockwise
        except QhullError:
            pass
    if len(xy) == 0:
        return xy
    axis = xy[np.argmax(np.ptp(xy, axis=0)) if len(xy) > 1 else 0]
    order = np.argsort(xy @ (axis - xy.mean(axis=0) + 1e-12))
    return xy[[order[0], order[-1]]]


def polygon_area(poly: np.ndarray) -> float:
    """Area (m^2) of a simple polygon by the shoelace formula."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _clip(subject: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The part of ``subject`` left of the directed edge a -> b."""
    def side(p):
        return (b[0] - a[0]) * (p[..., 1] - a[1]) - (b[1] - a[1]) * (p[..., 0] - a[0])

    out = []
    for i in range(len(subject)):
        p, q = subject[i], subject[(i + 1) % len(subject)]
        sp, sq = side(p), side(q)
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            out.append(p + (q - p) * (sp / (sp - sq)))
    return np.array(out).reshape(-1, 2)


def intersection_area(p: np.ndarray, q: np.ndarray) -> float:
    """Area (m^2) shared by two convex counter-clockwise polygons."""
    if len(p) < 3 or len(q) < 3:
        return 0.0
    clipped = p
    for i in range(len(q)):
        clipped = _clip(clipped, q[i], q[(i + 1) % len(q)])
        if len(clipped) < 3:
            return 0.0
    return polygon_area(clipped)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (m) from points (N, 2) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def contains(poly: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) True where points lie inside (or on) a convex counter-clockwise polygon."""
    points = np.atleast_2d(points)
    if len(poly) < 3:
        return np.zeros(len(points), bool)
    inside = np.ones(len(points), bool)
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        inside &= (b[0] - a[0]) * (points[:, 1] - a[1]) - (b[1] - a[1]) * (points[:, 0] - a[0]) >= -1e-12
    return inside


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Smallest gap (m) between two convex polygons; 0 when they touch or overlap."""
    if len(p) == 0 or len(q) == 0:
        return float("inf")
    if contains(p, q).any() or contains(q, p).any() or intersection_area(p, q) > 0:
        return 0.0
    best = np.inf
    for a_poly, b_poly in ((p, q), (q, p)):
        n = len(b_poly)
        for i in range(max(n, 1)):
            a, b = b_poly[i], b_poly[(i + 1) % n]
            best = min(best, float(_segment_distance(a_poly, a, b).min()))
    return best
