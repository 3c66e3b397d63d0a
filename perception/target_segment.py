"""The target's points in a world-frame cloud, found without ground truth.

The cell's convention: the target stands on the table near a known work-area
centre. The cloud (world frame, z up, table top at z = 0) is thinned on a voxel
grid, the table removed (points below ``table_margin_m``), isolated points (flying
pixels) dropped, and the rest split into
connected components in a joint space of position and chromaticity (colour with
brightness divided out, so shading does not split an object but two touching
objects of different colours part). The target is the component with the most
points within ``core_radius_m`` of the centre's vertical axis. Its own axis is a circle
fit to its points' xy (the camera sees one side only).
"""

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.errors import PerceptionError

VOXEL_M = 0.003
LINK_M = 0.006  # points closer than this (in the joint space) belong together
CHROMA_SCALE_M = 0.15  # metres per unit of chromaticity: a difference of 0.04 weighs like 6 mm
MIN_POINTS = 30
MIN_NEIGHBOURS = 4  # within LINK_M, counting itself: fewer marks an isolated (flying) pixel


@dataclass(frozen=True)
class TargetEstimate:
    """The segmented target (world frame, m): its points, bounds, axis and radius about it."""

    points: np.ndarray  # (N,3)
    lo: np.ndarray  # (3,) bounds
    hi: np.ndarray
    axis_xy: np.ndarray  # (2,) the vertical axis: a circle fitted to the points' xy
    radius_m: float  # 95th percentile of the points' distance from that axis
    others: np.ndarray  # (M,3) every other non-table point (obstacles)


def _voxel_thin(points: np.ndarray, colours: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    keys = np.floor(points / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[first], colours[first]


def _axis_xy(points: np.ndarray) -> np.ndarray:
    """The vertical axis of an upright object seen from one side: a least-squares (Kasa) circle fit to
    the xy of its middle height band; the median would sit towards the camera, on the seen half."""
    z0, z1 = np.percentile(points[:, 2], [20, 80])
    band = points[(points[:, 2] >= z0) & (points[:, 2] <= z1), :2]
    if len(band) < 10:
        band = points[:, :2]
    A = np.column_stack([2 * band, np.ones(len(band))])
    (cx, cy, _), *_ = np.linalg.lstsq(A, (band ** 2).sum(axis=1), rcond=None)
    centre = np.array([cx, cy])
    spread = np.ptp(band, axis=0).max()
    # A flat face fits a huge circle: then fall back to the bounds' centre.
    return centre if np.linalg.norm(centre - band.mean(axis=0)) < spread else 0.5 * (band.min(0) + band.max(0))


def segment_target(points_world: np.ndarray, colours: np.ndarray, centre_xy, *, table_margin_m: float = 0.004,
                   core_radius_m: float = 0.03) -> TargetEstimate:
    """Segment the target nearest ``centre_xy`` (m, world) from a coloured world-frame cloud."""
    points_world = np.asarray(points_world, float)
    colours = np.asarray(colours, float) if colours is not None else np.full((len(points_world), 3), 128.0)
    above = points_world[:, 2] > table_margin_m
    pts, cols = _voxel_thin(points_world[above], colours[above], VOXEL_M)
    # Flying pixels at depth edges stand alone in space: drop points with few neighbours.
    neighbours = cKDTree(pts).query_ball_point(pts, LINK_M, return_length=True)
    keep = neighbours > MIN_NEIGHBOURS
    pts, cols = pts[keep], cols[keep]
    if len(pts) < MIN_POINTS:
        raise PerceptionError(f"only {len(pts)} points above the table (need {MIN_POINTS}); nothing to segment")
    chroma = cols / np.maximum(cols.sum(axis=1, keepdims=True), 1.0)
    feature = np.hstack([pts, chroma * CHROMA_SCALE_M])
    pairs = cKDTree(feature).query_pairs(LINK_M, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts)))
    _, label = connected_components(graph, directed=False)
    centre = np.asarray(centre_xy, float)
    core = np.linalg.norm(pts[:, :2] - centre, axis=1) < core_radius_m
    if not core.any():
        raise PerceptionError(f"no points within {core_radius_m} m of the work-area centre {centre.tolist()}; "
                              "is the target there and in view?")
    counts = np.bincount(label[core], minlength=label.max() + 1)
    chosen = label == int(np.argmax(counts))
    if chosen.sum() < MIN_POINTS:
        raise PerceptionError(f"the target segment has {int(chosen.sum())} points (need {MIN_POINTS})")
    target = pts[chosen]
    axis = _axis_xy(target)
    radius = float(np.percentile(np.linalg.norm(target[:, :2] - axis, axis=1), 95))
    return TargetEstimate(target, target.min(axis=0), target.max(axis=0), axis, radius, pts[~chosen])
