"""Feature-based global registration from Open3D: RANSAC on FPFH and FGR.

Both match FPFH descriptors of the scene to those of the model and return
``T_scene_model`` (computed scene -> model, then inverted). Radii are fractions
of the model diameter so they work in any units; they follow Open3D's tutorial
ratios (normal radius 2 voxels, feature radius 5 voxels, match 1.5 voxels) with
the voxel taken as ~4% of the diameter, about two model spacings at 1k points.
"""

import numpy as np

from core.transforms import invert

from ..method_output import MethodOutput
from ._open3d import o3d, point_cloud

VOXEL_FRACTION = 0.04         # of the model diameter (0.08 and 0.12 did no better)
NORMAL_RADIUS_VOXELS = 2.0
FEATURE_RADIUS_VOXELS = 5.0
MATCH_DISTANCE_VOXELS = 1.5
RANSAC_MAX_ITERATIONS = 100_000  # Open3D's defaults
RANSAC_CONFIDENCE = 0.999


def _diameter(points: np.ndarray) -> float:
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))


def _features(points: np.ndarray, voxel: float):
    lib = o3d()
    cloud = point_cloud(points)
    cloud.estimate_normals(lib.geometry.KDTreeSearchParamHybrid(
        radius=NORMAL_RADIUS_VOXELS * voxel, max_nn=30))
    fpfh = lib.pipelines.registration.compute_fpfh_feature(
        cloud, lib.geometry.KDTreeSearchParamHybrid(radius=FEATURE_RADIUS_VOXELS * voxel,
                                                    max_nn=100))
    return cloud, fpfh


def register_ransac_fpfh(model, scene, *, estimate_scale, rng) -> MethodOutput:
    lib = o3d()
    reg = lib.pipelines.registration
    voxel = VOXEL_FRACTION * _diameter(model)
    src, src_f = _features(scene, voxel)
    tgt, tgt_f = _features(model, voxel)
    dist = MATCH_DISTANCE_VOXELS * voxel
    # Open3D's RANSAC draws from Open3D's own process-wide generator, not from rng, and its
    # worker threads share that generator, so which thread draws which sample depends on
    # scheduling: seeding alone gave a different pose in about 1 of 6 runs on a loaded machine.
    # Seeded and on one thread the answer repeats; both settings are Open3D's own state, touched
    # only here and restored afterwards.
    threads = lib.utility.get_max_threads()
    lib.utility.set_max_threads(1)
    try:
        lib.utility.random.seed(int(rng.integers(2**31)))
        result = reg.registration_ransac_based_on_feature_matching(
            src, tgt, src_f, tgt_f, True, dist, reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
             reg.CorrespondenceCheckerBasedOnDistance(dist)],
            reg.RANSACConvergenceCriteria(RANSAC_MAX_ITERATIONS, RANSAC_CONFIDENCE))
    finally:
        lib.utility.set_max_threads(threads)
    return _output(result)


def register_fgr(model, scene, *, estimate_scale, rng) -> MethodOutput:
    lib = o3d()
    reg = lib.pipelines.registration
    voxel = VOXEL_FRACTION * _diameter(model)
    src, src_f = _features(scene, voxel)
    tgt, tgt_f = _features(model, voxel)
    option = reg.FastGlobalRegistrationOption(
        maximum_correspondence_distance=MATCH_DISTANCE_VOXELS * voxel)
    return _output(reg.registration_fgr_based_on_feature_matching(src, tgt, src_f, tgt_f, option))


def _output(result) -> MethodOutput:
    T = invert(np.asarray(result.transformation))
    return MethodOutput(T, np.ones(3), 1, bool(result.fitness > 0),
                        {"fitness": float(result.fitness)})
