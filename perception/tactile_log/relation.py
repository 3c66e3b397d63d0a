"""L(c, M_t): where an object segment lies relative to the posed model, along gravity.

The model's silhouette is its points projected on the plane normal to gravity,
rasterised at ``cell`` metres, closed (one cell dilation, holes filled) so the gaps
between sparse model points do not count as outside. With heights measured up
(along -gravity) and the model's height span [h_min, h_max]:

- ``under``: the centroid projects inside the silhouette and lies below h_min + band;
- ``in``: it projects inside the silhouette and lies within (h_min + band, h_max] (a cavity);
- ``on``: anything else (above the object, or beside it, outside the silhouette).

``band`` (1 cm by default) is the object's bottom layer: what the object rests on is a
support even when its centroid sits at the object's bottom height (a flat tray under a
bowl), while a ball in a mug sits its radius above the mug's floor.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .types import IN, ON, UNDER


def horizontal_basis(gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e1, e2, up): two unit vectors spanning the horizontal plane and up = -gravity."""
    up = -np.asarray(gravity, float) / np.linalg.norm(gravity)
    seed = np.eye(3)[np.argmin(np.abs(up))]
    e1 = np.cross(up, seed)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1), up


@dataclass(frozen=True)
class Silhouette:
    """The posed model's footprint along gravity and its height span (camera frame, m)."""

    basis: np.ndarray    # (3,3) rows e1, e2, up
    origin: np.ndarray   # (2,) plane coordinates of grid cell (0, 0)
    cell: float
    occupied: np.ndarray  # (H,W) bool
    h_min: float
    h_max: float

    @classmethod
    def of(cls, posed_model: np.ndarray, gravity: np.ndarray, cell: float = 0.01) -> "Silhouette":
        basis = np.vstack(horizontal_basis(gravity))
        local = posed_model @ basis.T
        origin = local[:, :2].min(axis=0) - 2 * cell
        ij = np.floor((local[:, :2] - origin) / cell).astype(np.int64)
        grid = np.zeros(tuple(ij.max(axis=0) + 3), bool)
        grid[ij[:, 0], ij[:, 1]] = True
        grid = ndimage.binary_fill_holes(ndimage.binary_dilation(grid))
        return cls(basis, origin, cell, grid, float(local[:, 2].min()), float(local[:, 2].max()))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) whether each point's vertical projection falls inside the silhouette."""
        local = np.atleast_2d(points) @ self.basis.T
        ij = np.floor((local[:, :2] - self.origin) / self.cell).astype(np.int64)
        inside = np.all((ij >= 0) & (ij < self.occupied.shape), axis=1)
        out = np.zeros(len(ij), bool)
        out[inside] = self.occupied[ij[inside, 0], ij[inside, 1]]
        return out

    def height(self, points: np.ndarray) -> np.ndarray:
        return np.atleast_2d(points) @ self.basis[2]


def relation(centroids: np.ndarray, silhouette: Silhouette, band: float = 0.01) -> np.ndarray:
    """(K,) type code (ON, IN or UNDER) of each segment centroid (K,3)."""
    inside = silhouette.contains(centroids)
    h = silhouette.height(centroids)
    bottom = silhouette.h_min + band
    out = np.full(len(h), ON, np.uint8)
    out[inside & (h <= bottom)] = UNDER
    out[inside & (h > bottom) & (h <= silhouette.h_max)] = IN
    return out
