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

from ..global_search import Refined, global_search
from ..method_output import MethodOutput
from ..pose import rigid_fit

P_NORM = 0.4            # Bouaziz et al.'s recommended p
MU = 10.0               # ADMM penalty (their default), in RMS-radius units
MAX_ICP = 100           # correspondence updates
MAX_ADMM = 20           # ADMM iterations per correspondence set (their code allows
                        # 100; 20 keeps the benchmark affordable, ICP steps continue)
STOP = 1e-5             # max point motion (RMS radii) that ends either loop


def sicp_refine(model, scene, T_init, p=P_NORM, mu=MU, max_icp=MAX_ICP) -> MethodOutput:
    """Refine ``T_init`` (``T_scene_model``) with sparse ICP, scene moving onto model."""
    unit = float(np.sqrt(((model - model.mean(axis=0)) ** 2).sum(axis=1).mean()))
    Y_all, X0 = model / unit, scene / unit
    tree = cKDTree(Y_all)
    T = invert(T_init)  # scene -> model
    T[:3, 3] /= unit
    it, converged = 0, False
    for it in range(1, max_icp + 1):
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


def register_sicp(model, scene, *, estimate_scale, rng, p=P_NORM, mu=MU) -> MethodOutput:
    """Sparse ICP from the centroid-aligned input pose."""
    T0 = make_T(t=scene.mean(axis=0) - model.mean(axis=0))
    return sicp_refine(model, scene, T0, p, mu)


def register_sa_sicp(model, scene, *, estimate_scale, rng, annealing=None, p=P_NORM, mu=MU,
                     **search) -> MethodOutput:
    """The S-TIQF global search with sparse ICP as the refiner (the paper's SA+S-ICP)."""

    def refine(T, scale, max_iterations):
        out = sicp_refine(model, scene, T, p, mu, max_iterations or MAX_ICP)
        return Refined(out.T, out.scale, out.iterations, out.converged, out.info)

    found = global_search(model, scene, rng, refine, scale_init=np.ones(3),
                          estimate_scale=False, annealing=annealing, **search)
    best = found.best
    info = {"annealing_cost": found.annealing_cost, "robust_cost": found.cost,
            "rounds": found.rounds}
    return MethodOutput(best.T, best.scale, best.iterations, best.converged, info,
                        [(f.T, f.scale) for f, _ in found.fits])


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
