"""A synthetic, asymmetric test object: fast, and independent of shared/ data."""

import numpy as np
from scipy.spatial.transform import Rotation

from core.transforms import apply, make_T


def blob_surface(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n,3) points on a lumpy, asymmetric closed surface about 2 units across.

    A star-shaped surface r(direction) with low-order harmonics on an ellipsoid:
    no rotational symmetry, smooth enough for 1k-point models.
    """
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x, y, z = d.T
    r = (1.0 + 0.25 * x * y + 0.2 * np.sin(2.0 * z + 0.5) + 0.3 * x**3 + 0.15 * y
         - 0.1 * y * z + 0.1 * np.cos(3.0 * x * z))
    return d * r[:, None] * np.array([1.0, 0.75, 0.55])


def random_pose(rng: np.random.Generator) -> np.ndarray:
    """The benchmark's pose: position in [-5, 5]^3, rotation uniform over SO(3)."""
    return make_T(Rotation.random(random_state=rng.integers(2**32)).as_matrix(),
                  rng.uniform(-5.0, 5.0, size=3))


def posed_scene(n: int, rng: np.random.Generator, scale=None):
    """(scene, T_true): n fresh surface points (optionally scaled) moved by a pose."""
    T = random_pose(rng)
    pts = blob_surface(n, rng)
    if scale is not None:
        pts = pts * scale
    return apply(T, pts), T
