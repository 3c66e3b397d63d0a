"""S-TIQF: scale estimation, annealing start, then the quaternion filter.

The global pipeline behind ``register(..., method="stiqf")``:
1. a first isotropic scale guess from the clouds' spreads (when scale is asked);
2. simulated annealing over pose (and per-axis scale) from 10 random restarts,
   its best distinct states screened by a short TIQF run (``global_search``);
3. TIQF with Best-Buddies Pairs from the best state to convergence, refining pose
   and, when asked, per-axis scale.
"""

from dataclasses import replace

import numpy as np

from core.transforms import matrix_to_quat

from .annealing import AnnealingConfig
from .correspondences import ModelIndex
from .global_search import Refined, global_search
from .method_output import MethodOutput
from .scale import isotropic_scale_guess
from .tiqf import TiqfConfig, tiqf
from .uncertainty import pose_covariance


def register_stiqf(model: np.ndarray, scene: np.ndarray, *, estimate_scale: bool,
                   rng: np.random.Generator, annealing: AnnealingConfig | None = None,
                   filter_config: TiqfConfig | None = None, **search) -> MethodOutput:
    """Pose ``T_scene_model`` (and per-axis scale) of the model in the scene.

    ``search`` may set ``candidates`` and ``max_rounds`` of the global search.
    """
    config = filter_config or TiqfConfig()
    index = ModelIndex.build(model)

    def refine(T, scale, max_iterations):
        cfg = config if max_iterations is None else replace(config, max_iterations=max_iterations)
        r = tiqf(model, scene, T, scale_init=scale, estimate_scale=estimate_scale,
                 config=cfg, index=index)
        return Refined(r.T, r.scale, r.iterations, r.converged, {"pairs": r.pairs}, r.P)

    scale0 = np.full(3, isotropic_scale_guess(model, scene) if estimate_scale else 1.0)
    found = global_search(model, scene, rng, refine, scale_init=scale0,
                          estimate_scale=estimate_scale, annealing=annealing, **search)
    best = found.best
    covariance = None
    if best.P is not None:
        meas_var = (config.measurement_std_spacings * index.spacing * float(np.mean(best.scale))) ** 2
        covariance = pose_covariance(matrix_to_quat(best.T[:3, :3]), best.P, best.T, scene,
                                     meas_var, best.info["pairs"])
    info = {"annealing_cost": found.annealing_cost, "robust_cost": found.cost,
            "sampling_floor": found.floor, "rounds": found.rounds, **best.info}
    return MethodOutput(best.T, best.scale, best.iterations, best.converged, info,
                        [(f.T, f.scale) for f, _ in found.fits], covariance)
