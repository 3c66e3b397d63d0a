"""Mesh loading, uniform surface sampling and normalisation of benchmark objects.

Everything is in the object's own (model) frame. Units are those of the mesh file
until :func:`normalise_to_cube` maps the mesh into the ``[-1, 1]^3`` cube, after
which they are "normalised units" (the longest bounding-box side spans 2).
Sampling draws from a caller-supplied ``numpy.random.Generator`` so that every
benchmark trial is reproducible from its seed.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import PerceptionError


@dataclass(frozen=True)
class TriangleMesh:
    """A triangle mesh: ``vertices`` (V,3) float64 and ``triangles`` (F,3) int."""

    vertices: np.ndarray
    triangles: np.ndarray

    def triangle_areas(self) -> np.ndarray:
        """(F,) area of each triangle, in squared mesh units."""
        a, b, c = (self.vertices[self.triangles[:, k]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def load_mesh(path: str | Path) -> TriangleMesh:
    """Read a .ply/.obj/.stl mesh with Open3D (imported lazily: it is heavy)."""
    import open3d as o3d

    mesh = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.triangles, dtype=np.int64)
    if len(vertices) == 0 or len(triangles) == 0:
        raise PerceptionError(f"mesh {path} has no triangles; check the file format")
    return TriangleMesh(vertices, triangles)


def normalise_to_cube(mesh: TriangleMesh) -> TriangleMesh:
    """Centre the bounding box at the origin and scale its longest side to 2.

    The result fits the ``[-1, 1]^3`` cube, the benchmark's normalised frame.
    """
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    half_extent = float((hi - lo).max()) / 2.0
    if half_extent <= 0.0:
        raise PerceptionError("mesh is a single point; it cannot be normalised")
    centred = mesh.vertices - (lo + hi) / 2.0
    return TriangleMesh(centred / half_extent, mesh.triangles)


def sample_surface(mesh: TriangleMesh, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n,3) points drawn uniformly over the mesh surface (area-weighted).

    Triangles are picked with probability proportional to their area, then a point
    is drawn uniformly inside each picked triangle with the square-root trick.
    """
    areas = mesh.triangle_areas()
    faces = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    a, b, c = (mesh.vertices[mesh.triangles[faces, k]] for k in range(3))
    return ((1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b
            + (r1 * r2)[:, None] * c)


def sample_half_space(mesh: TriangleMesh, n: int, rng: np.random.Generator,
                      direction: np.ndarray) -> np.ndarray:
    """(n,3) surface points with ``(p - centroid) . direction > 0`` only.

    Models a partial scene (one camera view, or touches on one side). Draws in
    batches until n points are kept; a half-space through the centroid always
    holds a fair share of the surface, so this terminates quickly.
    """
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    centre = sample_surface(mesh, 4096, rng).mean(axis=0)
    kept: list[np.ndarray] = []
    count = 0
    while count < n:
        batch = sample_surface(mesh, 4 * n, rng)
        batch = batch[(batch - centre) @ direction > 0.0]
        kept.append(batch)
        count += len(batch)
    return np.concatenate(kept)[:n]
