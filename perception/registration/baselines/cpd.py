"""Rigid Coherent Point Drift (Myronenko & Song, 2010), written in numpy.

The model points are the centroids of a Gaussian mixture that moves onto the
scene points (the data), with a uniform component absorbing outliers. EM alternates
soft assignments (E-step) with the closed-form rigid motion and the common
variance (M-step). The model as mixture and the scene as data suits sparse and
partial scenes: unmatched centroids simply receive little weight.
"""

import numpy as np

from core.transforms import make_T

from ..method_output import MethodOutput

OUTLIER_WEIGHT = 0.1    # w, the uniform component's share: Myronenko's usual 0.1
MAX_ITERATIONS = 150    # EM converges in tens of iterations on these sizes
TOLERANCE = 1e-6        # relative change of the variance that ends EM


def register_cpd(model, scene, *, estimate_scale, rng, w=OUTLIER_WEIGHT,
                 max_iterations=MAX_ITERATIONS) -> MethodOutput:
    """``T_scene_model`` (and an isotropic scale when asked) by rigid CPD."""
    X, Y = scene, model
    R, t, s = np.eye(3), X.mean(axis=0) - Y.mean(axis=0), 1.0
    sigma2 = _initial_variance(X, Y, R, t, s)
    it, converged = 0, False
    for it in range(1, max_iterations + 1):
        P = _posteriors(X, Y, R, t, s, sigma2, w)
        R, t, s_new, sigma2_new = _maximise(X, Y, P, estimate_scale)
        s = s_new if estimate_scale else 1.0
        if abs(sigma2_new - sigma2) <= TOLERANCE * sigma2 or sigma2_new <= 1e-12:
            sigma2, converged = max(sigma2_new, 1e-12), True
            break
        sigma2 = max(sigma2_new, 1e-12)
    T = make_T(R, t)
    return MethodOutput(T, np.full(3, s), it, converged, {"sigma2": float(sigma2)})


def _initial_variance(X, Y, R, t, s) -> float:
    return float(_squared_distances(s * Y @ R.T + t, X).mean() / 3.0)


def _squared_distances(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(len(A), len(B)) squared distances via |a|^2 + |b|^2 - 2 a.b (one matmul)."""
    d2 = (A**2).sum(axis=1)[:, None] + (B**2).sum(axis=1)[None, :] - 2.0 * A @ B.T
    return np.maximum(d2, 0.0)


def _posteriors(X, Y, R, t, s, sigma2, w) -> np.ndarray:
    """(M, N) posterior of centroid m given data point n."""
    d2 = _squared_distances(s * Y @ R.T + t, X)
    M, N = len(Y), len(X)
    # subtract each column's minimum before exp: avoids underflow to all-zero columns
    shift = d2.min(axis=0, keepdims=True)
    G = np.exp(-(d2 - shift) / (2.0 * sigma2))
    c = (2.0 * np.pi * sigma2) ** 1.5 * w / (1.0 - w) * M / N
    # a data point far from every centroid goes to the uniform (outlier) component
    return G / (G.sum(axis=0, keepdims=True) + c * np.exp(np.minimum(shift / (2.0 * sigma2), 700.0)))


def _maximise(X, Y, P, estimate_scale):
    """Closed-form M-step: rotation, translation, scale and variance."""
    Np = P.sum()
    if Np < 1e-12:
        return np.eye(3), X.mean(axis=0) - Y.mean(axis=0), 1.0, 1e-12
    mu_x = (P.sum(axis=0) @ X) / Np
    mu_y = (P.sum(axis=1) @ Y) / Np
    Xc, Yc = X - mu_x, Y - mu_y
    A = Xc.T @ P.T @ Yc
    U, _, Vt = np.linalg.svd(A)
    C = np.diag([1.0, 1.0, np.linalg.det(U @ Vt)])
    R = U @ C @ Vt
    trAR = float(np.trace(A.T @ R))
    yPy = float((P.sum(axis=1) * (Yc**2).sum(axis=1)).sum())
    xPx = float((P.sum(axis=0) * (Xc**2).sum(axis=1)).sum())
    s = trAR / yPy if estimate_scale else 1.0
    t = mu_x - s * R @ mu_y
    sigma2 = (xPx - s * trAR) / (Np * 3.0)
    return R, t, s, abs(sigma2)
