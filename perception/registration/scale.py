"""Per-axis (3-DoF) scale of the model, in the model frame.

The scene is modelled as ``q = R diag(s) p + t``. A first, isotropic guess comes
from the spread of the clouds before any rotation is known; TIQF then refines
the three factors with Gauss-Newton steps on point-to-plane residuals.
"""

import numpy as np

SCALE_BOUNDS = (0.25, 4.0)   # beyond 4x the "same object" assumption is void
MAX_LOG_STEP = 0.1           # at most ~10% change per iteration: the matches were
                             # made at the old scale and only hold near it
ROBUST_WIDTH = 2.0           # Cauchy width in median absolute residuals
RIDGE = 1e-3                 # relative Tikhonov term: an axis no normal constrains
                             # (a flat patch) keeps its scale instead of drifting


def scale_step(scene_unscaled: np.ndarray, feet: np.ndarray, normals: np.ndarray,
               scale: np.ndarray) -> np.ndarray:
    """One Gauss-Newton step on log-scale from point-to-plane residuals.

    ``scene_unscaled`` are matched scene points mapped into the unscaled model
    frame, x = R^T (q - t) / s; ``feet``/``normals`` their surface matches there.
    With s -> s exp(delta), x_k -> x_k (1 - delta_k), so the residual
    n.(x - f) changes by -sum_k n_k x_k delta_k: a 3-parameter linear problem.
    Only the normal direction is used; along the surface the matches carry no
    information about scale (they follow the scene point wherever it slides).
    """
    d = ((scene_unscaled - feet) * normals).sum(axis=1)
    # Cauchy weights: matches on thin parts or sharp folds, where the local surface
    # fit straddles two sheets, have large residuals and would bias the scale
    c = ROBUST_WIDTH * max(float(np.median(np.abs(d))), 1e-12)
    w = 1.0 / (1.0 + (d / c) ** 2)
    J = normals * scene_unscaled
    Jw = J * w[:, None]
    JtJ = Jw.T @ J
    JtJ += RIDGE * np.trace(JtJ) / 3.0 * np.eye(3)
    delta = np.linalg.solve(JtJ, Jw.T @ d)
    delta = np.clip(delta, -MAX_LOG_STEP, MAX_LOG_STEP)
    return np.clip(scale * np.exp(delta), *SCALE_BOUNDS)


def isotropic_scale_guess(model: np.ndarray, scene: np.ndarray) -> float:
    """Ratio of RMS radii about the centroids: the scale if the scene covers the
    object as uniformly as the model does (true for full surface samples)."""
    r_scene = np.sqrt(((scene - scene.mean(axis=0)) ** 2).sum(axis=1).mean())
    r_model = np.sqrt(((model - model.mean(axis=0)) ** 2).sum(axis=1).mean())
    return float(np.clip(r_scene / r_model, *SCALE_BOUNDS))
