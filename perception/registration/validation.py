"""Input checks shared by every registration method."""

import numpy as np

from core.errors import PerceptionError

MIN_SCENE_POINTS = 3  # three non-collinear points are the least that fix a rotation


def as_cloud(points, name: str, min_points: int) -> np.ndarray:
    """Return ``points`` as an (N,3) float64 array or raise ``PerceptionError``."""
    try:
        cloud = np.asarray(points, dtype=np.float64)
    except (ValueError, TypeError) as exc:  # strings, objects, ragged rows
        raise PerceptionError(
            f"{name} is not a numeric (N, 3) array ({type(points).__name__}: {exc}); "
            "pass coordinates as floats, one row of x, y, z per point") from None
    if cloud.size == 0:
        raise PerceptionError(f"{name} is empty; registration needs at least {min_points} points")
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise PerceptionError(f"{name} must be an (N, 3) array, got shape {cloud.shape}")
    if len(cloud) < min_points:
        raise PerceptionError(
            f"{name} has {len(cloud)} points; registration needs at least {min_points}")
    if not np.isfinite(cloud).all():
        bad = int((~np.isfinite(cloud)).any(axis=1).sum())
        raise PerceptionError(f"{name} has {bad} points with NaN or inf; drop them first")
    return cloud


def check_not_collinear(cloud: np.ndarray, name: str, rel_tol: float = 1e-6) -> None:
    """Raise when all points lie on one line (rotation about it is unobservable)."""
    centred = cloud - cloud.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] == 0.0 or sv[1] <= rel_tol * sv[0]:
        raise PerceptionError(
            f"{name} points are collinear (singular values {sv.round(9).tolist()}); "
            "the rotation about their line cannot be estimated: add points off the line")


def validate_inputs(model, scene) -> tuple[np.ndarray, np.ndarray]:
    """Checked (model, scene) clouds for :func:`perception.registration.register`."""
    model = as_cloud(model, "model", 1)
    scene = as_cloud(scene, "scene", MIN_SCENE_POINTS)
    check_not_collinear(scene, "scene")
    if len(model) >= MIN_SCENE_POINTS:
        check_not_collinear(model, "model")
    else:
        raise PerceptionError(f"model has {len(model)} points; need at least {MIN_SCENE_POINTS}")
    return model, scene
