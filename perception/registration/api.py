"""The one entry point: ``register(model, scene, method=...)``."""

import time

import numpy as np
from scipy.spatial import cKDTree

from .ambiguity import assess
from .hypotheses import distinct_hypotheses
from .methods import get_method
from .pose import fit_cost
from .result import Registration
from .validation import validate_inputs


def register(model, scene, method: str = "stiqf", *, estimate_scale: bool = False,
             seed: int | None = None, **options) -> Registration:
    """Register a dense ``model`` (N,3) onto a sensed ``scene`` (M,3).

    Returns ``Registration.T`` = ``T_scene_model`` with ``scene ~= T @ (scale *
    model)``; both clouds in the same units (metres in the cell). ``seed`` fixes
    the random restarts and sampling of stochastic methods (Open3D's RANSAC
    included). ``options`` go to the method (e.g. ``annealing=AnnealingConfig(...)``
    for S-TIQF). The result carries the distinct hypotheses the method found,
    the filter's covariance (S-TIQF) and an ambiguity flag with its reason.
    Raises ``PerceptionError`` for unusable input (see ``validation``).
    """
    model, scene = validate_inputs(model, scene)
    fn = get_method(method)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    out = fn(model, scene, estimate_scale=estimate_scale, rng=rng, **options)
    scale = np.asarray(out.scale, float)
    cost = fit_cost(out.T, scene, cKDTree(model * scale))
    answers = [(out.T, scale)] + list(out.hypotheses[1:] if out.hypotheses else [])
    hypotheses = distinct_hypotheses(answers, scene, model)
    verdict = assess(model, scene, hypotheses, estimate_scale)
    runtime = time.perf_counter() - start  # the hypotheses and the flag are part of the answer
    info = {**out.info, "stability": verdict.stability, "strip_ratio": verdict.strip_ratio,
            "rival_ratio": verdict.rival_ratio}
    return Registration(out.T, scale, cost, out.iterations, out.converged, runtime,
                        method, info, hypotheses, out.covariance, verdict.ambiguous,
                        verdict.reason)
