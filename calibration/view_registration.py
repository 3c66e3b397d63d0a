"""One view's registration onto the tactile cloud: S-TIQF's filter from bounded starts.

The correction a calibration looks for is small in rotation (the extrinsic's rotation
error, a few degrees) but can move the object by centimetres (that error times the
viewing distance), and S-TIQF's global search from uniformly random rotations throws
that prior away: on partial views of near-symmetric objects it returned half-turns.
So the search here is S-TIQF's own local stage (the translation-invariant quaternion
filter with Best-Buddies Pairs and MLS projection, ``perception.registration.tiqf``)
started from a grid of translations that covers the configured maximum correction, its
best few refined to convergence; the distinct answers and the ambiguity verdict come
from the registration package's own hypothesis and ambiguity tests (issue 13).
Frames: the model is the view's cloud in the world through the current extrinsic, the
scene the tactile cloud (world); ``T`` maps the first onto the second.
"""

from dataclasses import dataclass, replace
from itertools import product

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import make_T
from perception.registration.ambiguity import assess
from perception.registration.correspondences import ModelIndex
from perception.registration.global_search import sampling_floor
from perception.registration.hypotheses import distinct_hypotheses, score
from perception.registration.tiqf import TiqfConfig, tiqf

SCREEN_ITERATIONS = 8  # filter iterations per start before the best few are kept
REFINED = 3            # starts refined to convergence


@dataclass
class ViewRegistration:
    T: np.ndarray  # correction in the world: tactile ~= T @ visual
    cost: float  # robust RMSE (m) of the tactile points' distances to the view
    inlier_ratio: float
    converged: bool
    ambiguous: bool
    ambiguity_reason: str


def register_view(model: np.ndarray, scene: np.ndarray, *, max_shift_m: float) -> ViewRegistration:
    """Correction ``T`` (world) with ``scene ~= T @ model``, searched within ``max_shift_m``."""
    index = ModelIndex.build(model)
    floor = sampling_floor(cKDTree(model))
    step = max_shift_m / 2
    starts = [make_T(None, np.array(d) * step) for d in product((-1, 0, 1), repeat=3)]
    quick = replace(TiqfConfig(), max_iterations=SCREEN_ITERATIONS)
    screened = []
    for T0 in starts:
        r = tiqf(model, scene, T0, config=quick, index=index)
        screened.append((score(r.T, np.ones(3), scene, model, floor)[0], r.T))
    screened.sort(key=lambda c: c[0])
    fits = [tiqf(model, scene, T, index=index) for _, T in screened[:REFINED]]
    ranked = sorted(fits, key=lambda r: score(r.T, np.ones(3), scene, model, floor)[0])
    hypotheses = distinct_hypotheses([(r.T, np.ones(3)) for r in ranked], scene, model)
    verdict = assess(model, scene, hypotheses, False, index)
    best = hypotheses[0]
    return ViewRegistration(best.T, best.cost, best.inlier_ratio, ranked[0].converged, verdict.ambiguous,
                            verdict.reason)
