"""6-DoF object tracking in depth images by Particle Swarm Optimisation (the seed's tracker).

Each frame, a swarm searches a pose correction around a prediction (the last pose, its
centroid moved on at constant velocity).
A particle is a 6-vector: a translation (m) and a rotation vector (rad) about the
predicted model centroid, both in the camera frame. Its cost is the seed's robust
depth cost over the model points visible from the camera:

    E = mean_inliers(|r| / th_dist) + sigmoid(gain * (outlier_ratio - centre)) + prior

where r = D(u, v) - z is the depth residual of a model point projected to pixel (u, v),
inliers have |r| < th_dist and outliers are the rest (including points projected off
the image). Pixels without depth (0) say nothing and are skipped. Self-occluded model
points are dropped by a coarse z-buffer of the posed model. ``prior`` is a small
quadratic pull towards the prediction (our addition): it keeps the pose still along
directions the depth cannot see (a bowl's rotation about its axis).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.errors import PerceptionError


@dataclass(frozen=True)
class PSOParams:
    """Swarm size, search box and cost shape; lengths in m, angles in rad."""

    particles: int = 30
    iterations: int = 16
    max_translation: float = 0.03   # search half-width per axis around the prediction
    max_rotation: float = 0.2
    inertia: float = 0.72
    cognitive: float = 1.5
    social: float = 1.5
    th_dist: float = 0.012          # inlier depth residual bound
    outlier_gain: float = 10.0
    outlier_centre: float = 0.5
    prior_weight: float = 0.1       # cost of a correction of max_translation / max_rotation
    zbuffer_px: int = 6             # z-buffer cell (px) of the self-occlusion test
    zbuffer_tol: float = 0.01       # points this far behind the nearest in their cell are hidden
    max_points: int = 400           # model points used by the cost (evenly subsampled)


def _transform(deltas: np.ndarray, T: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(P,4,4) poses: each delta applied on the left of T, rotating about ``centre``."""
    R = Rotation.from_rotvec(deltas[:, 3:]).as_matrix()
    out = np.repeat(T[None], len(deltas), axis=0)
    out[:, :3, :3] = R @ T[:3, :3]
    out[:, :3, 3] = np.einsum("pij,j->pi", R, T[:3, 3] - centre) + centre + deltas[:, :3]
    return out


class DepthCost:
    """The robust cost of many candidate poses against one depth image (vectorised)."""

    def __init__(self, depth_m: np.ndarray, K: np.ndarray, model: np.ndarray, params: PSOParams):
        self.depth, self.K, self.p = depth_m, K, params
        step = max(1, int(np.ceil(len(model) / params.max_points)))
        self.model = np.asarray(model, float)[::step]

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        p, (h, w) = self.p, self.depth.shape
        pts = np.matmul(self.model[None], poses[:, :3, :3].transpose(0, 2, 1)) + poses[:, None, :3, 3]
        z = pts[..., 2]
        front = z > 1e-3
        zs = np.where(front, z, 1.0)
        u = np.round(self.K[0, 0] * pts[..., 0] / zs + self.K[0, 2]).astype(np.int64)
        v = np.round(self.K[1, 1] * pts[..., 1] / zs + self.K[1, 2]).astype(np.int64)
        on_image = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        visible = on_image & self._unoccluded(u, v, z, on_image)
        D = np.zeros_like(z)
        D[on_image] = self.depth[v[on_image], u[on_image]]
        measured = visible & (D > 0)
        r = np.abs(D - z)
        inlier = measured & (r < p.th_dist)
        n_in = inlier.sum(axis=1)
        n_out = (measured & ~inlier).sum(axis=1) + (~on_image).sum(axis=1)
        mean_in = np.where(n_in > 0, (np.where(inlier, r, 0).sum(axis=1) / p.th_dist) / np.maximum(n_in, 1), 1.0)
        ratio = n_out / np.maximum(n_in + n_out, 1)
        return mean_in + 1.0 / (1.0 + np.exp(-p.outlier_gain * (ratio - p.outlier_centre)))

    def _unoccluded(self, u, v, z, on_image) -> np.ndarray:
        """Points within zbuffer_tol of the nearest model point in their z-buffer cell."""
        c = self.p.zbuffer_px
        cols = -(-self.depth.shape[1] // c)
        cell = np.where(on_image, (v // c) * cols + (u // c), 0)
        flat = cell + np.arange(len(z))[:, None] * (cols * (-(-self.depth.shape[0] // c)))
        zbuf = np.full(int(flat.max()) + 1, np.inf)
        np.minimum.at(zbuf, flat[on_image], z[on_image])
        return z <= zbuf[flat] + self.p.zbuffer_tol


@dataclass(frozen=True)
class TrackStep:
    """One frame's tracking result."""

    T_camera_object: np.ndarray
    cost: float


class PSOTracker:
    """Tracks ``T_camera_object`` from a given first-frame pose, one depth image at a time."""

    def __init__(self, model: np.ndarray, K: np.ndarray, T_first: np.ndarray, *,
                 params: PSOParams = PSOParams(), seed: int = 0):
        model = np.asarray(model, float)
        if model.ndim != 2 or model.shape[1] != 3 or len(model) < 10:
            raise PerceptionError(f"the tracker needs an (N,3) model with N >= 10 points, got {model.shape}")
        T_first = np.asarray(T_first, float)
        if T_first.shape != (4, 4) or not np.allclose(T_first[:3, :3] @ T_first[:3, :3].T, np.eye(3), atol=1e-4):
            raise PerceptionError("the first pose must be a 4x4 rigid transform (T_camera_object); check its rotation")
        self.model, self.K, self.p = model, np.asarray(K, float), params
        self._rng = np.random.default_rng(seed)
        self._T, self._T_prev = T_first.copy(), None

    def predict(self) -> np.ndarray:
        """The last pose moved on by the last step's translation of the model centroid.

        Rotation is not extrapolated: along a direction the depth cannot see (a bowl's
        spin) a small error would otherwise feed on itself frame after frame.
        """
        if self._T_prev is None:
            return self._T
        c = self.model.mean(axis=0)
        step = (self._T[:3, :3] @ c + self._T[:3, 3]) - (self._T_prev[:3, :3] @ c + self._T_prev[:3, 3])
        out = self._T.copy()
        out[:3, 3] += step
        return out

    def step(self, depth_m: np.ndarray, *, first: bool = False) -> TrackStep:
        """Track into a new depth image (metres, 0 = no reading). ``first``: keep the given pose."""
        if first:
            return TrackStep(self._T.copy(), float("nan"))
        T_pred = self.predict()
        centre = T_pred[:3, :3] @ self.model.mean(axis=0) + T_pred[:3, 3]
        cost = DepthCost(depth_m, self.K, self.model, self.p)
        best, best_cost = self._swarm(cost, T_pred, centre)
        T_new = _transform(best[None], T_pred, centre)[0]
        self._T_prev, self._T = self._T, T_new
        return TrackStep(T_new, best_cost)

    def _swarm(self, cost: DepthCost, T_pred: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, float]:
        p, rng = self.p, self._rng
        half = np.array([p.max_translation] * 3 + [p.max_rotation] * 3)
        x = rng.uniform(-half, half, (p.particles, 6))
        x[0] = 0.0  # the prediction itself
        if self._T_prev is not None:  # and the last pose (the object may have stopped)
            back = self._T @ np.linalg.inv(T_pred)
            x[1, :3] = back[:3, 3] + back[:3, :3] @ centre - centre
            x[1, 3:] = Rotation.from_matrix(back[:3, :3]).as_rotvec()
            x[1] = np.clip(x[1], -half, half)
        vel = rng.uniform(-half, half, x.shape) * 0.1
        f = self._evaluate(cost, x, T_pred, centre, half)
        pbest, pcost = x.copy(), f.copy()
        g = int(np.argmin(pcost))
        for _ in range(p.iterations):
            r1, r2 = rng.random(x.shape), rng.random(x.shape)
            vel = p.inertia * vel + p.cognitive * r1 * (pbest - x) + p.social * r2 * (pbest[g] - x)
            x = np.clip(x + vel, -half, half)
            f = self._evaluate(cost, x, T_pred, centre, half)
            better = f < pcost
            pbest[better], pcost[better] = x[better], f[better]
            g = int(np.argmin(pcost))
        return pbest[g], float(pcost[g])

    def _evaluate(self, cost, x, T_pred, centre, half) -> np.ndarray:
        prior = self.p.prior_weight * np.sum((x / half) ** 2, axis=1)
        return cost(_transform(x, T_pred, centre)) + prior
