"""Simulated-annealing initial alignment: the global stage of S-TIQF.

Searches the pose (and, when asked, the per-axis model scale) that minimises the
RMSE of the nearest-model-point distances of the scene points. Ten chains start
from uniformly random rotations with the centroids aligned and run side by side,
vectorised, so one distance look-up per step serves every chain. Moves shrink
with the temperature (geometric cooling t' = zeta t), an uphill move is accepted
with probability exp(-dc / t), and a chain stops once it has not improved for a
while. A chain's state maps scene -> model: p = (R (q - q_mean) + c) / s.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from core.transforms import make_T

from .distance_field import DistanceField


@dataclass(frozen=True)
class AnnealingConfig:
    """Constants of the annealing; docs/registration.md explains each choice."""

    restarts: int = 10             # issue 3: 10 random restarts (run as parallel chains)
    zeta: float = 0.95             # geometric cooling factor per step
    start_temperature: float = 0.1 # times the median starting cost
    final_temperature: float = 1e-3  # relative to the start: cooling stops there
    rotation_step: float = 0.6     # rad, proposal spread at the start temperature
    translation_step: float = 0.2  # times the model RMS radius, at the start
    log_scale_step: float = 0.03   # per-axis log-scale spread at the start: small, the
                                   # filter fits per-axis scale far better; wider moves
                                   # diluted the rotation search (92% vs 100% success)
    log_scale_bound: float = 0.5   # |log s - log s_guess| <= 0.5: within a factor 1.65
                                   # of the isotropic guess (wide enough for the
                                   # benchmark's 0.7-1.3 per-axis factors)
    min_step_fraction: float = 0.05  # steps never shrink below 5% of the start
    stall_steps: int = 40          # a chain stops after this many steps without
                                   # a 0.1% improvement of its best cost
    translation_bound: float = 1.0 # times the model RMS radius
    proposals: int = 4             # moves tried per chain and step; the best one
                                   # faces the Metropolis test
    max_cost_points: int = 48      # scene points used in the annealing cost
    flip_proposals: int = 1        # of the K moves, this many are half-turns about a
                                   # random axis: lets a chain leave the upside-down
                                   # minimum that small steps cannot climb out of


@dataclass
class Candidate:
    """One chain's best state: ``T_scene_model``, per-axis scale, exact RMSE."""

    T: np.ndarray
    scale: np.ndarray
    cost: float


@dataclass
class AnnealingResult:
    candidates: list[Candidate]  # distinct chain results, best (lowest cost) first
    steps: int

    @property
    def T(self) -> np.ndarray:
        return self.candidates[0].T

    @property
    def scale(self) -> np.ndarray:
        return self.candidates[0].scale

    @property
    def cost(self) -> float:
        return self.candidates[0].cost


@dataclass
class _Chains:
    """States of all chains: rotations (C,3,3), centre offsets (C,3), log-scales (C,3)."""

    R: np.ndarray
    offset: np.ndarray
    log_s: np.ndarray

    def where(self, mask: np.ndarray, other: "_Chains") -> "_Chains":
        """Chains from ``other`` where ``mask``, else from self."""
        m3, m1 = mask[:, None, None], mask[:, None]
        return _Chains(np.where(m3, other.R, self.R), np.where(m1, other.offset, self.offset),
                       np.where(m1, other.log_s, self.log_s))


def anneal(model_tree: cKDTree, scene: np.ndarray, rng: np.random.Generator, *,
           scale_init: np.ndarray, estimate_scale: bool,
           config: AnnealingConfig = AnnealingConfig(),
           cost_cap: float = np.inf) -> AnnealingResult:
    """Best of ``config.restarts`` annealing chains for the scene on the model.

    ``cost_cap`` (point units) caps each point's distance in the RMSE, so that
    outliers cost a bounded amount whatever the pose.
    """
    model_pts = model_tree.data
    centre, radius = model_pts.mean(axis=0), _rms_radius(model_pts)
    local = _cost_points(scene - scene.mean(axis=0), config.max_cost_points, rng)
    grid = DistanceField.build(model_tree)
    field = lambda p: np.minimum(grid(p), cost_cap)  # noqa: E731
    C = config.restarts
    state = _Chains(Rotation.random(C, random_state=rng.integers(2**32)).as_matrix(),
                    np.zeros((C, 3)), np.tile(np.log(scale_init), (C, 1)))
    cost = _costs(field, local, state, centre)
    best, best_cost = state, cost.copy()
    temp0 = config.start_temperature * float(np.median(cost))
    stall, temp, steps = np.zeros(C, int), temp0, 0
    while temp > config.final_temperature * temp0 and (stall < config.stall_steps).any():
        steps += 1
        f = max(np.sqrt(temp / temp0), config.min_step_fraction)
        move, move_cost = _propose(field, local, rng, config, state, f, radius, centre,
                                   estimate_scale, np.log(scale_init))
        accept = rng.random(C) < np.exp(-np.maximum(move_cost - cost, 0.0) / temp)
        accept &= stall < config.stall_steps  # stopped chains stay where they are
        state, cost = state.where(accept, move), np.where(accept, move_cost, cost)
        stall = np.where(cost < best_cost * (1.0 - 1e-3), 0, stall + 1)
        better = cost < best_cost
        best, best_cost = best.where(better, state), np.where(better, cost, best_cost)
        temp *= config.zeta
    # The field blurs near the surface: pick the winner on exact distances.
    exact = _costs(lambda p: np.minimum(model_tree.query(p)[0], cost_cap),
                   scene - scene.mean(axis=0), best, centre)
    return _result(best, exact, centre, scene.mean(axis=0), steps)


def _cost_points(local, limit, rng):
    """A random subset of at most ``limit`` centred scene points."""
    if len(local) <= limit:
        return local
    return local[rng.choice(len(local), limit, replace=False)]


def _propose(distance, local, rng, config, state, f, radius, centre, estimate_scale,
             log_s0=0.0):
    """K moves per chain around its state; returns each chain's best move and cost."""
    C, K = len(state.offset), config.proposals
    t_step, offset_bound = config.translation_step * radius * f, config.translation_bound * radius
    rotvec = rng.normal(size=(C, K, 3)) * config.rotation_step * f
    n_flip = min(config.flip_proposals, K)
    if n_flip:
        axis = rng.normal(size=(C, n_flip, 3))
        rotvec[:, :n_flip] = np.pi * axis / np.linalg.norm(axis, axis=2, keepdims=True)
    turn = _rotvec_to_matrix(rotvec.reshape(-1, 3))
    R = turn @ np.repeat(state.R, K, axis=0)
    offset = np.repeat(state.offset, K, axis=0) + rng.normal(size=(C * K, 3)) * t_step
    offset = _clip_norm(offset, offset_bound)
    log_s = np.repeat(state.log_s, K, axis=0)
    if estimate_scale:
        log_s = log_s + rng.normal(size=(C * K, 3)) * config.log_scale_step * f
        log_s = np.clip(log_s, log_s0 - config.log_scale_bound, log_s0 + config.log_scale_bound)
    moves = _Chains(R, offset, log_s)
    cost = _costs(distance, local, moves, centre).reshape(C, K)
    pick = np.arange(C) * K + np.argmin(cost, axis=1)
    return _Chains(R[pick], offset[pick], log_s[pick]), cost.min(axis=1)


def _costs(distance, local, chains: _Chains, centre) -> np.ndarray:
    """(C,) RMSE per chain, in scene units.

    Distances are looked up in the unscaled model frame and multiplied back by
    the chain's mean scale: measured there alone, shrinking the scene (a large
    model scale) would shrink its residuals and always look better.
    """
    moved = (local @ chains.R.transpose(0, 2, 1)) + (centre + chains.offset)[:, None, :]
    moved = moved / np.exp(chains.log_s)[:, None, :]
    dist = distance(moved.reshape(-1, 3)).reshape(len(chains.offset), -1)
    return np.sqrt((dist**2).mean(axis=1)) * np.exp(chains.log_s.mean(axis=1))


def _rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """(K,3,3) rotations from (K,3) rotation vectors (Rodrigues, vectorised)."""
    angle = np.linalg.norm(v, axis=1)
    axis = v / np.maximum(angle, 1e-12)[:, None]
    x, y, z = axis.T
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -z, y, -x
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = z, -y, x
    s, c = np.sin(angle)[:, None, None], (1.0 - np.cos(angle))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


def _rms_radius(points):
    return float(np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean()))


def _clip_norm(v, bound):
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v * np.minimum(1.0, bound / np.maximum(n, 1e-300))


DISTINCT_DEG = 10.0  # chains closer than this in rotation found the same basin


def _result(best: _Chains, cost, model_centre, scene_centre, steps) -> AnnealingResult:
    """Chains' best states as ``T_scene_model`` candidates, lowest cost first.

    s*p = R_ms (q - q_mean) + c  =>  q = R_ms^T (s*p - c) + q_mean.
    """
    found: list[Candidate] = []
    for k in np.argsort(cost):
        R = best.R[k].T
        if any(_angle_deg(R, c.T[:3, :3]) < DISTINCT_DEG for c in found):
            continue
        c = model_centre + best.offset[k]
        found.append(Candidate(make_T(R, scene_centre - R @ c), np.exp(best.log_s[k]),
                               float(cost[k])))
    return AnnealingResult(found, steps)


def _angle_deg(Ra, Rb) -> float:
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
