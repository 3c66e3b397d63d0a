"""TIQF: the translation-invariant quaternion filter, the local stage of S-TIQF.

Each iteration matches the scene (moved into the model frame by the current
estimate) to the model with Best-Buddies Pairs, turns all pairs of matches into
translation-invariant relative vectors, updates a quaternion Kalman filter with
their pseudo-measurements, and recovers the translation in closed form from the
rotated centroids. Frames: ``T`` is ``T_scene_model`` throughout.
"""

from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError
from core.transforms import apply, invert, make_T, matrix_to_quat, quat_to_matrix

from . import quaternion_filter as qf
from .correspondences import (
    ModelIndex,
    best_buddies,
    project_to_mls_surface,
    project_to_quadric_surface,
    project_to_surface,
)
from .pose import pose_change, rigid_fit
from .scale import scale_step

ROTATION_SOLVERS = ("filter", "svd")


@dataclass(frozen=True)
class TiqfConfig:
    """Constants of the filter (tuned on seeds disjoint from the benchmark's; see
    docs/registration.md for the reasoning)."""

    max_iterations: int = 100         # issue 3: stop after 100 iterations
    tol_translation: float = 1e-4     # 0.1 mm when points are in metres (issue 3)
    tol_rotation_deg: float = 0.1     # issue 3
    tol_scale: float = 1e-4           # relative scale change per iteration (0.01%)
    prior_std: float = 1.0            # initial quaternion spread: trust the start only
                                      # loosely, the first update is then ~least squares
    process_std: float = 0.05         # per-iteration spread added back (~6 deg): matches
                                      # change between iterations, so old information ages
    measurement_std_spacings: float = 1.0  # pseudo-measurement noise in model spacings:
                                      # a match is off by about one sampling spacing
    surface_projection: str = "auto"  # where on the model surface a matched scene point
                                      # lands: "mls" plane, "quadric", "tangent" plane of
                                      # the vertex, or "none" (the vertex itself). "auto":
                                      # mls for pose alone (lowest ADD), quadric when
                                      # scale is estimated (the plane biases scale ~2%)
    rotation_solver: str = "filter"   # "filter": the quaternion Kalman filter (TIQF);
                                      # "svd": a Kabsch SVD solve of the same matches
                                      # each iteration, no memory (the ablation)
    min_pairs: int = 3                # fewer best buddies cannot fix a rotation
    gate: float = 3.0                 # drop pairs farther than 3x the median pair distance
                                      # (or 3 spacings, if larger): outliers that still
                                      # found a best buddy


@dataclass
class TiqfResult:
    T: np.ndarray
    scale: np.ndarray
    iterations: int
    converged: bool
    pairs: int
    P: np.ndarray | None = None  # final 4x4 quaternion covariance (filter only)


def tiqf(model_points: np.ndarray, scene: np.ndarray, T_init: np.ndarray, *,
         scale_init: np.ndarray | None = None, estimate_scale: bool = False,
         config: TiqfConfig = TiqfConfig(), index: ModelIndex | None = None) -> TiqfResult:
    """Refine ``T_init`` (``T_scene_model``) and optionally per-axis model scale.

    Matching happens in the unscaled model frame, so ``index`` (a prebuilt
    :class:`ModelIndex` of the unscaled ``model_points``) serves every scale and
    every candidate; the filter sees the matches scaled.
    """
    if config.rotation_solver not in ROTATION_SOLVERS:
        raise PerceptionError(
            f"TiqfConfig.rotation_solver is {config.rotation_solver!r}; "
            f"choose one of {ROTATION_SOLVERS}")
    scale = np.ones(3) if scale_init is None else np.asarray(scale_init, float).copy()
    index = index or ModelIndex.build(model_points)
    T = T_init.copy()
    state = qf.QuaternionState(matrix_to_quat(T[:3, :3]), np.eye(4) * config.prior_std**2)
    meas_var = (config.measurement_std_spacings * index.spacing * scale.mean()) ** 2
    converged, n_pairs, it = False, 0, 0
    for it in range(1, config.max_iterations + 1):
        pairs = _gated(_match(scene, T, scale, index, config, estimate_scale), index, config)
        n_pairs = len(pairs.scene_idx)
        if n_pairs < config.min_pairs:
            break
        a, b = pairs.model_points * scale, scene[pairs.scene_idx]
        if config.rotation_solver == "svd":
            T_new = rigid_fit(a, b)
        else:
            state.P = state.P + np.eye(4) * config.process_std**2
            state = qf.update(state, qf.pair_information(a, b, np.ones(len(a))), meas_var)
            R = quat_to_matrix(state.x)
            T_new = make_T(R, b.mean(axis=0) - R @ a.mean(axis=0))
        new_scale = scale
        if estimate_scale and pairs.normals is not None:
            new_scale = scale_step(_unscaled(b, T_new, scale), pairs.model_points,
                                   pairs.normals, scale)
        dt, dr = pose_change(T, T_new)
        ds = float(np.max(np.abs(new_scale / scale - 1.0)))
        T, scale = T_new, new_scale
        if dt < config.tol_translation and dr < config.tol_rotation_deg and ds < config.tol_scale:
            converged = True
            break
    P = state.P if config.rotation_solver == "filter" and it > 0 else None
    return TiqfResult(T, scale, it, converged, n_pairs, P)


def _gated(pairs, index, config):
    if len(pairs.distances) == 0:
        return pairs
    limit = config.gate * max(float(np.median(pairs.distances)), index.spacing)
    keep = pairs.distances <= limit
    if keep.all():
        return pairs
    return type(pairs)(pairs.scene_idx[keep], pairs.model_idx[keep], pairs.model_points[keep],
                       pairs.distances[keep],
                       None if pairs.normals is None else pairs.normals[keep])


def _unscaled(scene_points, T, scale):
    """Scene points in the unscaled model frame: x = R^T (q - t) / s."""
    return apply(invert(T), scene_points) / scale


def _match(scene, T, scale, index, config, estimate_scale):
    scene_in_model = _unscaled(scene, T, scale)
    pairs = best_buddies(scene_in_model, index)
    projection = config.surface_projection
    if projection == "auto":
        projection = "quadric" if estimate_scale else "mls"
    if len(pairs.scene_idx) and projection == "mls":
        pairs = project_to_mls_surface(pairs, scene_in_model, index)
    elif len(pairs.scene_idx) and projection == "quadric":
        pairs = project_to_quadric_surface(pairs, scene_in_model, index)
    elif len(pairs.scene_idx) and projection == "tangent":
        pairs = project_to_surface(pairs, scene_in_model, index)
    return pairs
