"""The joint refinement of the in situ calibration: one least-squares over every view's
point-to-surface residuals.

Each view's visual cloud stays in its camera frame, where its local surfaces are computed
once: per point, a quadric height field ``h(u, v)`` fitted to its k nearest points in their
principal frame (a plane alone would sit inside a curved surface by its sagitta, ~0.6 mm
over 1 cm of a 4 cm bottle, and 1.5 mm depth noise needs k ~ 30 points to average out). The tactile points (world) are mapped
into each view's camera frame through ``A_i @ X`` (``A_i`` the view's flange in the world,
or the identity for a static camera) and scored against the nearest plane. Gauss-Newton
with Huber weights moves ``X`` on the right, ``X @ exp(xi)``, until the step is below
0.01 mm / 0.001 deg.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from calibration.se3 import exp_se3
from core.transforms import apply, invert

HUBER_M = 0.001  # residuals beyond 1 mm are down-weighted (depth noise is ~1.5 mm per point)
STEP_TOL_M, STEP_TOL_RAD = 1e-5, np.radians(0.001)


@dataclass
class ViewSurface:
    """One view's local surfaces in its camera frame and the pose it was seen from."""

    centroids: np.ndarray  # (N,3) camera frame, m
    frames: np.ndarray  # (N,3,3) columns t1, t2, n (n towards the camera)
    coeffs: np.ndarray  # (N,6) h = a u^2 + b uv + c v^2 + d u + e v + f (m)
    tree: cKDTree
    A: np.ndarray  # T_world_flange of the view (eye-in-hand) or the identity (static camera)


def view_surface(points_camera: np.ndarray, A: np.ndarray, k: int) -> ViewSurface:
    """Each point's k-neighbourhood: centroid, principal frame and quadric height field."""
    tree = cKDTree(points_camera)
    _, idx = tree.query(points_camera, k=min(k, len(points_camera)))
    nb = points_camera[idx]
    centroids = nb.mean(axis=1)
    d = nb - centroids[:, None]
    frames = np.linalg.eigh(np.einsum("nki,nkj->nij", d, d))[1][:, :, ::-1]  # t1, t2 (largest first), n
    flip = np.sign(np.einsum("ij,ij->i", frames[:, :, 2], -centroids))
    frames[:, :, 2] *= flip[:, None]
    frames[:, :, 1] *= flip[:, None]  # keep the frame right-handed
    local = np.einsum("nki,nij->nkj", d, frames)
    u, v, h = local[..., 0], local[..., 1], local[..., 2]
    M = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=-1)
    coeffs = np.linalg.solve(np.einsum("nki,nkj->nij", M, M) + 1e-12 * np.eye(6), np.einsum("nki,nk->ni", M, h)[..., None])[..., 0]
    return ViewSurface(centroids, frames, coeffs, cKDTree(centroids), np.asarray(A, float))


@dataclass
class ViewFit:
    """A view's residuals at a pose: taxel points on its surface and their signed distances (m)."""

    matched: int
    residuals: np.ndarray

    @property
    def rms_m(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2))) if len(self.residuals) else float("nan")


def _rows(surface: ViewSurface, X: np.ndarray, tactile_world: np.ndarray, gate_m: float):
    """(Jacobian rows, residuals) of the taxel points within ``gate_m`` of the view's surface."""
    q = apply(invert(surface.A @ X), tactile_world)
    dist, idx = surface.tree.query(q, distance_upper_bound=gate_m * 3)
    ok = np.isfinite(dist)
    q, idx = q[ok], idx[ok]
    F, co = surface.frames[idx], surface.coeffs[idx]
    u, v, w = np.einsum("ni,nij->nj", q - surface.centroids[idx], F).T
    h = co[:, 0] * u * u + co[:, 1] * u * v + co[:, 2] * v * v + co[:, 3] * u + co[:, 4] * v + co[:, 5]
    r = w - h
    grad = np.stack([-(2 * co[:, 0] * u + co[:, 1] * v + co[:, 3]), -(co[:, 1] * u + 2 * co[:, 2] * v + co[:, 4]),
                     np.ones_like(u)], axis=1)
    n = np.einsum("nij,nj->ni", F, grad)  # d r / d q, camera frame
    norm = np.linalg.norm(n, axis=1)
    r, n = r / norm, n / norm[:, None]
    keep = (np.abs(r) <= gate_m) & (np.hypot(u, v) <= gate_m * 3)
    q, n, r = q[keep], n[keep], r[keep]
    J = np.hstack([-np.cross(q, n), -n])  # d r / d (omega, v) of X @ exp(xi)
    return J, r, q, n


def view_fit(surface: ViewSurface, X: np.ndarray, tactile_world: np.ndarray, gate_m: float) -> ViewFit:
    r = _rows(surface, X, tactile_world, gate_m)[1]
    return ViewFit(len(r), r)


def refine_jointly(surfaces: list[ViewSurface], X0: np.ndarray, tactile_world: np.ndarray, *,
                   gate_m: float, iterations: int) -> tuple[np.ndarray, int]:
    """``X`` minimising the Huber point-to-plane cost over all views; (X, iterations used)."""
    X = np.asarray(X0, float).copy()
    for it in range(1, iterations + 1):
        rows = [_rows(s, X, tactile_world, gate_m) for s in surfaces]
        J = np.vstack([row[0] for row in rows])
        r = np.concatenate([row[1] for row in rows])
        if len(r) < 6:
            return X, it
        xi = _huber_step(J, r)
        X = X @ exp_se3(xi)
        if np.linalg.norm(xi[3:]) < STEP_TOL_M and np.linalg.norm(xi[:3]) < STEP_TOL_RAD:
            return X, it
    return X, iterations


def _huber_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    w = np.minimum(1.0, HUBER_M / np.maximum(np.abs(r), 1e-12))
    H = J.T @ (J * w[:, None]) + 1e-9 * np.eye(J.shape[1])
    return -np.linalg.solve(H, J.T @ (w * r))


def refine_with_base(surfaces: list[ViewSurface], X0: np.ndarray, B0: np.ndarray, tactile_world: np.ndarray, *,
                     gate_m: float, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """X and the robot's base B (``T_world_base``) together; the surfaces' ``A`` are flange poses in the base.

    B moves on the right too, ``B @ exp(eta)``: a taxel point in the base frame ``q_b = exp(-eta) B^-1 q``
    changes by ``-(eta_w x q_b) - eta_v``, seen along the surface normal in the base frame.
    """
    X, B = np.asarray(X0, float).copy(), np.asarray(B0, float).copy()
    for _ in range(iterations):
        blocks, res = [], []
        q_base = apply(invert(B), tactile_world)
        for s in surfaces:
            J_x, r, q_c, n_c = _rows(s, X, q_base, gate_m)
            T_base_camera = s.A @ X
            n_b = n_c @ T_base_camera[:3, :3].T
            q_b = apply(T_base_camera, q_c)
            blocks.append(np.hstack([J_x, -np.cross(q_b, n_b), -n_b]))
            res.append(r)
        J, r = np.vstack(blocks), np.concatenate(res)
        if len(r) < 12:
            break
        step = _huber_step(J, r)
        X, B = X @ exp_se3(step[:6]), B @ exp_se3(step[6:])
        if np.linalg.norm(step[3:6]) + np.linalg.norm(step[9:]) < STEP_TOL_M and np.linalg.norm(step[[0, 1, 2, 6, 7, 8]]) < STEP_TOL_RAD:
            break
    return X, B
