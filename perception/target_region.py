"""Which cells of the occupancy grid belong to the target's surface region: the gain's weights.

The grid's box holds the target, a margin of free space, the table and pieces of the
neighbouring clutter. Information about those is worth nothing to the cycle, so
every cell carries a weight in [0, 1], the probability that it belongs to the
target's region, and the expected gain counts ``weight x entropy``:

- prior: 1 inside the target's box (from its segment: the declutter top view's
  oriented box, or the oracle's bounds in the benchmark), falling off as a
  Gaussian of the distance outside it (the segment's box misses what the top view
  could not see);
- clutter: 0 in the cells holding the other objects' points (the scene
  segmentation) and in those where a camera return fell outside the target's
  segment (another object, or the table);
- target: 1 in the cells around a camera return inside the target's segment and
  around a contact (the box may be too small: the region grows where the target is seen).

World frame, metres. The weights never change the grid's probabilities: clutter
still blocks beams through it, the table still stops them.
"""

import numpy as np
from scipy.ndimage import binary_dilation

from core.errors import PerceptionError
from perception.occupancy import OccupancyGrid


class TargetRegion:
    """Per-cell weights (grid shape, float32) of the target's surface region over ``grid``."""

    def __init__(self, grid: OccupancyGrid, box_lo, box_hi, *, falloff_m: float,
                 obstacle_points: np.ndarray | None = None):
        box_lo, box_hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
        if box_lo.shape != (3,) or box_hi.shape != (3,) or np.any(box_hi <= box_lo):
            raise PerceptionError(f"target box lo={box_lo.tolist()} hi={box_hi.tolist()}: give two 3-vectors "
                                  "with lo < hi (the target segment's extent, world frame, m)")
        if not falloff_m > 0:
            raise PerceptionError(f"falloff_m={falloff_m}: the region's fall-off outside the box must be positive "
                                  "(e.g. 0.01 m)")
        self.grid = grid
        centres = grid.centres()
        outside = np.linalg.norm(np.maximum(0.0, np.maximum(box_lo - centres, centres - box_hi)), axis=-1)
        self.weights = np.exp(-0.5 * (outside / falloff_m) ** 2).astype(np.float32)
        if obstacle_points is not None and len(obstacle_points):
            self.mark_clutter(obstacle_points, dilate=1)

    def flat(self) -> np.ndarray:
        return self.weights.reshape(-1)

    def gain_weights(self, known_free_p: float) -> np.ndarray:
        """Flat weights for the gain now: the region's, and 0 where the grid knows the cell free
        (P < ``known_free_p``). Such a cell still holds some entropy (0.14 bits at P = 0.02)
        but nothing about the target's surface; counted, the free space one view crossed
        kept that view's own gain high and the next view went back to about the same place."""
        return np.where(self.grid.probability().reshape(-1) < known_free_p, 0.0, self.flat())

    def mark_clutter(self, points: np.ndarray, *, dilate: int = 0) -> None:
        """Cells holding ``points`` (world) of something else than the target: weight 0 (grown by ``dilate`` cells)."""
        self._set(points, 0.0, dilate)

    def mark_target(self, points: np.ndarray, *, dilate: int = 1) -> None:
        """Cells around the target's own points (world): weight 1, whatever was there before."""
        self._set(points, 1.0, dilate)

    def weighted_fraction(self) -> float:
        """Sum of the weights over the number of cells (how much of the box counts)."""
        return float(self.weights.mean())

    def _set(self, points: np.ndarray, value: float, dilate: int) -> None:
        cells = self.grid.cell_index(np.asarray(points, float).reshape(-1, 3))
        cells = cells[cells >= 0]
        if not len(cells):
            return
        mask = np.zeros(self.grid.size, bool)
        mask[cells] = True
        mask = mask.reshape(self.grid.shape)
        if dilate > 0:
            mask = binary_dilation(mask, iterations=dilate)
        self.weights[mask] = value

