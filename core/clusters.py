"""Euclidean clusters of a point cloud (single linkage), for every layer that segments points."""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def euclidean_clusters(points: np.ndarray, radius: float, min_size: int) -> np.ndarray:
    """(N,) segment id per point (0, 1, ... by decreasing size), -1 for segments under ``min_size``.

    Two points share a segment when a chain of points, each within ``radius`` (m) of the
    next, joins them (single linkage, as PCL's Euclidean cluster extraction).
    """
    n = len(points)
    if n == 0:
        return np.zeros(0, np.int64)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), bool), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, raw = connected_components(graph, directed=False)
    sizes = np.bincount(raw)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    ids = rank[raw]
    ids[sizes[raw] < min_size] = -1
    return ids
