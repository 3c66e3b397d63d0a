"""The global search shared by S-TIQF and its ablation ``sa_icp``.

Annealing proposes distinct starting poses; a short run of the local refiner
screens the best few; the winner is refined to convergence. When even the
winner fits clearly worse than the sampling floor of the model (the fit a correct
pose reaches on noise-free data), another annealing round with fresh random
restarts is tried, up to ``MAX_ROUNDS``, and the best result of all rounds is
kept. Only the refiner differs between S-TIQF (TIQF) and sa_icp (ICP).
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply, invert

from .annealing import AnnealingConfig, anneal

REFINED_CANDIDATES = 3  # distinct annealing results screened per round: the annealing
                        # cost is coarse (a tabulated distance on a scene subset), so
                        # its runner-up is sometimes the true basin
SCREEN_ITERATIONS = 10  # refiner iterations per screened candidate: most of the motion
                        # into a basin happens in the first few
MAX_ROUNDS = 3          # annealing rounds at most; later rounds run only on a poor fit
ACCEPT_RATIO = 1.15     # a fit within 1.15x the sampling floor ends the search. Correct
                        # poses on clean data sit at 0.8-1.2x (95% below 1.15 even at
                        # 20 points), wrong ones at 1.2-2x; a correct fit above the
                        # line only costs another round, 1.3 let wrong ones through
COST_CAP_FLOORS = 3.0   # distances are capped at 3 floors in the robust cost, so a few
                        # outliers cannot outvote the rest of the scene
ANNEAL_CAP_FLOORS = 5.0 # the annealing's cap is looser: at 3 floors most points of a
                        # random pose are capped and the landscape goes flat; 5 halved
                        # the failures with 10% outliers and cost nothing on clean data


@dataclass
class Refined:
    """A refiner's answer: ``T_scene_model``, per-axis scale, iterations, converged."""

    T: np.ndarray
    scale: np.ndarray
    iterations: int
    converged: bool
    info: dict = field(default_factory=dict)
    P: np.ndarray | None = None  # the filter's final 4x4 quaternion covariance, if any


# (T_init, scale_init, max_iterations or None for the refiner's own limit) -> Refined
Refiner = Callable[[np.ndarray, np.ndarray, int | None], Refined]


HYPOTHESIS_REFINE_RATIO = 2.0  # a runner-up within 2x the best robust cost is refined to
                               # convergence like the winner, so the costs the ambiguity
                               # test compares are of equally finished fits; worse ones
                               # cannot come near the ambiguity ratio and keep their
                               # screening fit (saves time)


@dataclass
class SearchResult:
    best: Refined
    cost: float     # robust (capped) RMSE of the best fit, scene units
    floor: float    # the model's sampling floor, same units
    rounds: int
    annealing_cost: float
    # every fit the search made (screened and final), best robust cost first; the
    # entry point keeps the distinct ones as hypotheses
    fits: list[tuple[Refined, float]] = field(default_factory=list)


def sampling_floor(tree: cKDTree) -> float:
    """RMS distance of each model point to its nearest other model point.

    Scene points drawn from the same surface sit about this far from the nearest
    model point when the pose is right (same sampling density, both random).
    """
    dist, _ = tree.query(tree.data, k=2)
    return float(np.sqrt(np.mean(dist[:, 1] ** 2)))


def robust_cost(T: np.ndarray, scale: np.ndarray, scene: np.ndarray, model: np.ndarray,
                cap: float) -> float:
    """RMSE of the scene's nearest-model distances, each capped at ``cap``."""
    dist, _ = cKDTree(model * scale).query(apply(invert(T), scene))
    return float(np.sqrt(np.mean(np.minimum(dist, cap) ** 2)))


def global_search(model: np.ndarray, scene: np.ndarray, rng: np.random.Generator,
                  refine: Refiner, *, scale_init: np.ndarray, estimate_scale: bool,
                  annealing: AnnealingConfig | None = None,
                  candidates: int = REFINED_CANDIDATES, max_rounds: int = MAX_ROUNDS,
                  anneal_cap: float = ANNEAL_CAP_FLOORS) -> SearchResult:
    tree = cKDTree(model)
    floor = sampling_floor(tree) * float(np.mean(scale_init))
    cap = COST_CAP_FLOORS * floor
    best_cost, first_cost, rounds = np.inf, np.nan, 0
    finished: list[tuple[Refined, float]] = []
    runner_ups: list[tuple[Refined, float]] = []
    for rounds in range(1, max_rounds + 1):
        start = anneal(tree, scene, rng, scale_init=scale_init, estimate_scale=estimate_scale,
                       config=annealing or AnnealingConfig(), cost_cap=anneal_cap * floor)
        first_cost = start.cost if rounds == 1 else first_cost
        screened = [refine(c.T, c.scale, SCREEN_ITERATIONS) for c in start.candidates[:candidates]]
        costs = [robust_cost(r.T, r.scale, scene, model, cap) for r in screened]
        k_win = int(np.argmin(costs))
        final = refine(screened[k_win].T, screened[k_win].scale, None)
        cost = robust_cost(final.T, final.scale, scene, model, cap)
        finished.append((final, cost))
        runner_ups += [(r, c) for k, (r, c) in enumerate(zip(screened, costs)) if k != k_win]
        best_cost = min(best_cost, cost)
        if best_cost <= ACCEPT_RATIO * floor:
            break
    fits = finished + _finish(runner_ups, best_cost, refine, scene, model, cap)
    fits.sort(key=lambda fc: fc[1])
    best, best_cost = fits[0]
    return SearchResult(best, best_cost, floor, rounds, first_cost, fits)


def _finish(runner_ups, best_cost, refine, scene, model, cap):
    """Refine to convergence the screened runner-ups that come near the best.

    A runner-up that then beats the winner becomes the answer: it is the better
    fit by the same yardstick.
    """
    out = []
    for fit, cost in runner_ups:
        if cost <= HYPOTHESIS_REFINE_RATIO * best_cost:
            fit = refine(fit.T, fit.scale, None)
            cost = robust_cost(fit.T, fit.scale, scene, model, cap)
        out.append((fit, cost))
    return out
