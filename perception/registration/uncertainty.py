"""The filter's quaternion covariance, turned into rotation and translation terms.

A small rotation ``phi`` (scene frame) applied on the left, ``R' = exp([phi]x) R``,
changes the quaternion by ``dq = 1/2 [0, phi] (x) q = 1/2 Psi(q) phi``, so
``phi = 2 Psi^T dq`` (Psi has orthonormal columns, tangent to the sphere at q).
The translation ``t = mean(q) - R mean(p)`` then moves by ``[R mean(p)]x phi``;
the scene centroid adds its own noise, ``sigma^2 / n`` per axis.
"""

import numpy as np

from .quaternion_filter import skew
from .result import PoseCovariance


def left_tangent(q: np.ndarray) -> np.ndarray:
    """(4,3) Psi(q): the columns of the right-multiplication matrix of q for i, j, k."""
    w, x, y, z = q
    return np.array([[-x, -y, -z],
                     [w, z, -y],
                     [-z, w, x],
                     [y, -x, w]])


def pose_covariance(q: np.ndarray, P: np.ndarray, T: np.ndarray, scene: np.ndarray,
                    measurement_var: float, n_pairs: int) -> PoseCovariance:
    """Covariance of ``T`` (``T_scene_model``) from the filter state (q, P).

    ``measurement_var`` (scene units^2) is the filter's match noise; ``n_pairs``
    the matches behind the centroids.
    """
    Psi = left_tangent(q)
    rot = 4.0 * Psi.T @ P @ Psi
    lever = scene.mean(axis=0) - T[:3, 3]   # R mean(p): model centroid of the matches, rotated
    S = skew(lever)
    trans = S @ rot @ S.T + np.eye(3) * measurement_var / max(n_pairs, 1)
    return PoseCovariance(P.copy(), 0.5 * (rot + rot.T), 0.5 * (trans + trans.T))
