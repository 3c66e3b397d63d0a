"""Pose and shape error metrics for registration results.

All poses are 4x4 ``T_scene_model`` (maps model points into the scene frame).
Distances are in the units of the model points (normalised units in the
benchmark, metres in the cell). ``scale`` arguments are per-axis factors applied
to the model points in the model frame before the rigid transform.
"""

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply, rotation_angle


def _posed(T: np.ndarray, model: np.ndarray, scale=None) -> np.ndarray:
    scaled = model if scale is None else model * np.asarray(scale, float)
    return apply(T, scaled)


def add(T_est, T_true, model, scale_est=None, scale_true=None) -> float:
    """Average distance of model points between estimated and true pose (ADD)."""
    diff = _posed(T_est, model, scale_est) - _posed(T_true, model, scale_true)
    return float(np.linalg.norm(diff, axis=1).mean())


def adi(T_est, T_true, model, scale_est=None, scale_true=None) -> float:
    """Symmetry-aware ADD (ADI, ADD-S): mean distance to the closest true point.

    Forgiving: a grossly wrong pose can still score low, so report ADD too.
    """
    truth = cKDTree(_posed(T_true, model, scale_true))
    dist, _ = truth.query(_posed(T_est, model, scale_est))
    return float(dist.mean())


def rotation_error_deg(T_est, T_true) -> float:
    """Angle (degrees) of the rotation taking the estimate to the truth."""
    return float(np.degrees(rotation_angle(T_est[:3, :3].T @ T_true[:3, :3])))


def translation_error(T_est, T_true) -> float:
    """Euclidean distance between the estimated and true translations."""
    return float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))


def model_diameter(model: np.ndarray) -> float:
    """Largest distance between two model points (exact, O(N^2) memory in chunks)."""
    best = 0.0
    for start in range(0, len(model), 512):
        block = model[start:start + 512]
        d2 = ((block[:, None, :] - model[None, :, :]) ** 2).sum(axis=2)
        best = max(best, float(d2.max()))
    return float(np.sqrt(best))


def is_success(add_value: float, diameter: float, fraction: float = 0.1) -> bool:
    """The usual success criterion: ADD below ``fraction`` of the model diameter."""
    return bool(add_value < fraction * diameter)


def chamfer_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance: mean NN distance a->b plus mean b->a.

    Uses plain (not squared) distances so the value is in point units.
    """
    d_ab, _ = cKDTree(b).query(a)
    d_ba, _ = cKDTree(a).query(b)
    return float(d_ab.mean() + d_ba.mean())


def chamfer_directions(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(mean NN distance a->b, mean NN distance b->a), plain distances in point units.

    With a = a reconstruction and b = the truth, the first is its accuracy and
    the second its completeness; their mean is the Chamfer distance reported by
    the reconstruction benchmark (half of :func:`chamfer_distance`).
    """
    d_ab, _ = cKDTree(b).query(a)
    d_ba, _ = cKDTree(a).query(b)
    return float(d_ab.mean()), float(d_ba.mean())
