"""Sparse ICP (Bouaziz, Tagliasacchi & Pauly, 2013), point-to-point, l_p with ADMM.

Minimises sum_i ||R x_i + t - y_i||_2^p (0 < p < 1) over the rigid motion, with
y_i the nearest model point: the l_p norm lets a few bad matches keep large
residuals without pulling the pose. Each ICP step solves the l_p problem by ADMM
on Z = R X + t - Y: an l_p shrinkage for Z, a rigid fit for (R, t), a dual step.
The scene moves onto the model (inverted at the end); coordinates are divided by
the model RMS radius so the penalty mu means the same for any object size.
"""

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply, invert, make_T

from ..method_output import MethodOutput
from ..pose import rigid_fit

P_NORM = 0.4            # Bouaziz et al.'s recommended p
MU = 10.0               # ADMM penalty (their default), in RMS-radius units
MAX_ICP = 100           # correspondence updates
MAX_ADMM = 20           # ADMM iterations per correspondence set (their code allows
                        # 100; 20 keeps the benchmark affordable, ICP steps continue)
STOP = 1e-5             # max point motion (RMS radii) that ends either loop


def register_sicp(model, scene, *, estimate_scale, rng, p=P_NORM, mu=MU) -> MethodOutput:
    unit = float(np.sqrt(((model - model.mean(axis=0)) ** 2).sum(axis=1).mean()))
    Y_all, X0 = model / unit, scene / unit
    tree = cKDTree(Y_all)
    T = make_T(t=Y_all.mean(axis=0) - X0.mean(axis=0))  # scene -> model, centroids aligned
    it, converged = 0, False
    for it in range(1, MAX_ICP + 1):
        X = apply(T, X0)
        Y = Y_all[tree.query(X)[1]]
        T_new = _admm(X0, Y, T, p, mu)
        moved = np.abs(apply(T_new, X0) - X).max()
        T = T_new
        if moved < STOP:
            converged = True
            break
    T[:3, 3] *= unit  # back to point units
    return MethodOutput(invert(T), np.ones(3), it, converged, {})


def _admm(X0, Y, T, p, mu):
    """Solve min sum ||T x_i - y_i||^p for fixed matches y_i; returns the new T."""
    lam = np.zeros_like(Y)
    for _ in range(MAX_ADMM):
        X = apply(T, X0)
        Z = shrink_lp(X - Y + lam / mu, p, mu)
        T_new = rigid_fit(X0, Y + Z - lam / mu)
        delta = apply(T_new, X0) - Y - Z
        lam = lam + mu * delta
        step = np.abs(apply(T_new, X0) - X).max()
        T = T_new
        if step < STOP and np.abs(delta).max() < STOP:
            break
    return T


def shrink_lp(H: np.ndarray, p: float, mu: float, iterations: int = 8) -> np.ndarray:
    """Row-wise argmin_z ||z||^p + mu/2 ||z - h||^2 (the l_p proximal step).

    The minimiser is z = a h/|h| with a = 0 below a threshold, else the larger
    root of a = |h| - (p/mu) a^(p-1), found by fixed-point iteration.
    """
    h = np.linalg.norm(H, axis=1)
    a_ba = (2.0 * (1.0 - p) / mu) ** (1.0 / (2.0 - p))
    threshold = a_ba + (p / mu) * a_ba ** (p - 1.0)
    a = h.copy()
    live = h > threshold
    for _ in range(iterations):
        a[live] = h[live] - (p / mu) * a[live] ** (p - 1.0)
    a[~live] = 0.0
    return H * (a / np.maximum(h, 1e-300))[:, None]
