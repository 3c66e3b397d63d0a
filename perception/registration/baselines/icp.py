"""Open3D point-to-point ICP, alone (``icp``) and after the annealing (``sa_icp``).

ICP registers the sparse scene onto the dense model and the result is inverted:
the other direction is dominated by model points with no scene counterpart.
"""

import numpy as np

from core.transforms import invert, make_T

from ..global_search import Refined, global_search
from ..method_output import MethodOutput
from ._open3d import o3d, point_cloud, rms_radius

ICP_MAX_ITERATIONS = 100        # same budget as TIQF
ICP_RELATIVE_TOLERANCE = 1e-6   # Open3D's default; stops on a flat fitness/RMSE
ICP_MATCH_RADII = 2.0           # max correspondence distance in model RMS radii:
                                # every point matches, as in textbook ICP


def icp_refine(model: np.ndarray, scene: np.ndarray, T_init: np.ndarray,
               max_distance: float | None = None,
               max_iterations: int = ICP_MAX_ITERATIONS) -> MethodOutput:
    """Refine ``T_init`` (``T_scene_model``) with point-to-point ICP scene -> model."""
    lib = o3d()
    reg = lib.pipelines.registration
    max_distance = max_distance or ICP_MATCH_RADII * rms_radius(model)
    result = reg.registration_icp(
        point_cloud(scene), point_cloud(model), max_distance, invert(T_init),
        reg.TransformationEstimationPointToPoint(),
        reg.ICPConvergenceCriteria(ICP_RELATIVE_TOLERANCE, ICP_RELATIVE_TOLERANCE,
                                   max_iterations))
    T = invert(np.asarray(result.transformation))
    # Open3D does not report its iteration count or whether it hit the limit
    return MethodOutput(T, np.ones(3), max_iterations, bool(result.fitness > 0),
                        {"fitness": float(result.fitness), "rmse": float(result.inlier_rmse)})


def register_icp(model, scene, *, estimate_scale, rng, max_distance=None) -> MethodOutput:
    """ICP from the centroid-aligned input pose."""
    T0 = make_T(t=scene.mean(axis=0) - model.mean(axis=0))
    return icp_refine(model, scene, T0, max_distance)


def register_sa_icp(model, scene, *, estimate_scale, rng, annealing=None,
                    max_distance=None, **search) -> MethodOutput:
    """S-TIQF with ICP in place of the filter: the same annealing rounds, screening
    and choice by cost (``global_search``). Isolates what the filter adds."""

    def refine(T, scale, max_iterations):
        out = icp_refine(model, scene, T, max_distance, max_iterations or ICP_MAX_ITERATIONS)
        return Refined(out.T, out.scale, out.iterations, out.converged, out.info)

    found = global_search(model, scene, rng, refine, scale_init=np.ones(3),
                          estimate_scale=False, annealing=annealing, **search)
    best = found.best
    info = {"annealing_cost": found.annealing_cost, "robust_cost": found.cost,
            "rounds": found.rounds, **best.info}
    return MethodOutput(best.T, best.scale, best.iterations, best.converged, info,
                        [(f.T, f.scale) for f, _ in found.fits])
