"""A tabulated nearest-model-point distance: the annealing's fast cost.

The annealing evaluates thousands of candidate poses; a KD-tree query costs about
0.8 us per point, a trilinear look-up in a precomputed grid of distances about a
fifth of that (1.5 ms vs 0.28 ms for 1920 points near a 1k-point model). The grid covers the model's bounding box plus a margin; outside
it the distance to the box is added to the value at the nearest box point (an
upper bound by the triangle inequality), which keeps far-off poses expensive.
Interpolation blurs the distance near the surface by about half a cell, so the
annealing uses the field to search and exact KD-tree distances to choose.
"""

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

FIELD_CELLS = 32      # cells along the longest box side: ~2 model spacings for a
                      # 1k-point model, built in ~25 ms (see docs/registration.md)
FIELD_CAP_CELLS = 6   # distances beyond 6 cells (~1/5 of the object) are stored as 6
FIELD_MARGIN = 0.15   # box margin, as a fraction of the longest model extent


@dataclass
class DistanceField:
    origin: np.ndarray   # (3,) corner of the grid, model frame
    cell: float          # cell size, point units
    values: np.ndarray   # (nx, ny, nz) distance at the grid nodes

    @classmethod
    def build(cls, tree: cKDTree, cells: int = FIELD_CELLS,
              margin: float = FIELD_MARGIN) -> "DistanceField":
        lo, hi = tree.data.min(axis=0), tree.data.max(axis=0)
        pad = margin * float((hi - lo).max())
        lo, hi = lo - pad, hi + pad
        cell = float((hi - lo).max()) / cells
        shape = np.ceil((hi - lo) / cell).astype(int) + 1
        axes = [lo[k] + cell * np.arange(shape[k]) for k in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        # Far nodes are capped: the KD search then prunes early (3x faster build)
        # and a pose whose points are all far away is simply "bad".
        cap = FIELD_CAP_CELLS * cell
        dist, _ = tree.query(nodes, distance_upper_bound=cap)
        return cls(lo, cell, np.minimum(dist, cap).reshape(shape))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(N,) approximate distance (point units) of (N,3) model-frame points."""
        g = (points - self.origin) / self.cell
        inside = np.clip(g, 0.0, np.array(self.values.shape) - 1.0)
        outside = np.sqrt(((g - inside) ** 2).sum(axis=1)) * self.cell
        # order=1 is trilinear interpolation, done in C (3x faster than numpy gathers)
        inner = map_coordinates(self.values, inside.T, order=1, prefilter=False)
        return inner + outside
