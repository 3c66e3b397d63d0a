"""Small pose helpers used by the registration methods (frames: model, scene)."""

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply, invert, make_T, rotation_angle


def fit_cost(T_scene_model: np.ndarray, scene: np.ndarray, model_tree: cKDTree,
             scale: np.ndarray | None = None) -> float:
    """RMSE (point units) of each scene point's distance to its nearest model point.

    ``model_tree`` indexes the model points already multiplied by ``scale``.
    """
    dist, _ = model_tree.query(apply(invert(T_scene_model), scene))
    return float(np.sqrt(np.mean(dist**2)))


def rigid_fit(source: np.ndarray, target: np.ndarray,
              weights: np.ndarray | None = None) -> np.ndarray:
    """Least-squares rigid T with ``target ~= T @ source`` (Kabsch/Umeyama, no scale)."""
    w = np.ones(len(source)) if weights is None else weights
    w = w / w.sum()
    mu_s, mu_t = w @ source, w @ target
    cov = (target - mu_t).T @ ((source - mu_s) * w[:, None])
    U, _, Vt = np.linalg.svd(cov)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    return make_T(R, mu_t - R @ mu_s)


def pose_change(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(translation distance, rotation angle in degrees) between two poses."""
    delta = invert(T_a) @ T_b
    return float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])), float(
        np.degrees(rotation_angle(delta[:3, :3])))
