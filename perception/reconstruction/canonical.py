"""The normalised frame the network works in, and the way back to the world.

The cell sees a target standing upright on the table (gravity along world -z),
at an unknown position and yaw and of an unknown size. The network therefore
gets its input in a *normalised canonical frame*:

* rotation: the world's, or the rotation of ``T_world_guess`` when the caller
  has an object pose guess (then the output is in the category's canonical
  orientation, handle along +x, to the guess's accuracy). Training covers every
  yaw, so no guess is needed; it must be upright (z along world z) either way.
* origin: the centroid of the input points (in that rotation).
* unit: the RMS distance of the input points from their centroid (m), so
  ``p_norm = R^T (p_world - c) / scale``.

The way back is ``p_world = T_world_canonical @ (scale * p_norm)``, where
``T_world_canonical`` is a rigid 4x4 (rotation R, translation c). Training
targets are normalised with the *input's* centroid and scale, so the network
learns where the unseen side lies relative to what was seen.
"""

from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError
from core.transforms import apply, invert, make_T

SCHEME = "centroid-rms-v1"  # recorded in checkpoints: a change of scheme needs retraining
MIN_SCALE_M = 1e-3  # an input spread under 1 mm is one point, not an object


@dataclass(frozen=True)
class Normalisation:
    """``T_world_canonical`` (4x4, m) and ``scale`` (m per normalised unit)."""

    T_world_canonical: np.ndarray
    scale: float

    def to_world(self, points_norm: np.ndarray) -> np.ndarray:
        """(N,3) normalised points -> world frame (m)."""
        return apply(self.T_world_canonical, self.scale * np.asarray(points_norm, float))

    def from_world(self, points_world: np.ndarray) -> np.ndarray:
        """(N,3) world points (m) -> normalised frame (units of ``scale``)."""
        return apply(invert(self.T_world_canonical), np.asarray(points_world, float)) / self.scale


def normalise(points_world: np.ndarray, T_world_guess: np.ndarray | None = None
              ) -> tuple[np.ndarray, Normalisation]:
    """Normalised (N,3) points and the :class:`Normalisation` that maps them back.

    ``points_world`` (N,3) m; ``T_world_guess`` an optional 4x4 ``T_world_object``
    whose rotation fixes the canonical orientation (its translation is not used:
    the centroid of the input is the origin, as in training).
    """
    pts = check_points(points_world, "points_world")
    R = np.eye(3) if T_world_guess is None else check_pose(T_world_guess)[:3, :3]
    local = pts @ R  # rows: R^T p
    centre_local = local.mean(axis=0)
    scale = float(np.sqrt(((local - centre_local) ** 2).sum(axis=1).mean()))
    if scale < MIN_SCALE_M:
        raise PerceptionError(f"points_world spread {scale * 1000:.3f} mm around their centroid "
                              f"(< {MIN_SCALE_M * 1000:.0f} mm): not an object; pass the target's "
                              "points in metres, not one repeated point or millimetres/1000")
    norm = Normalisation(make_T(R, R @ centre_local), scale)
    return (local - centre_local) / scale, norm


def check_points(points, name: str, min_points: int = 3) -> np.ndarray:
    """(N,3) finite float64 array, or a PerceptionError naming ``name`` and the fix."""
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise PerceptionError(f"{name} must be an (N,3) array of numbers; "
                              f"got {type(points).__name__}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise PerceptionError(f"{name} has shape {pts.shape}; expected (N,3) points in metres")
    if len(pts) < min_points:
        raise PerceptionError(f"{name} has {len(pts)} points; need at least {min_points} "
                              "(explore longer: more views or touches)")
    if not np.isfinite(pts).all():
        bad = int((~np.isfinite(pts).all(axis=1)).sum())
        raise PerceptionError(f"{name} holds {bad} NaN/inf points; drop invalid depth readings first")
    return pts


def check_pose(T) -> np.ndarray:
    """4x4 finite rigid transform, or a PerceptionError naming T_world_guess."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise PerceptionError(f"T_world_guess must be a finite 4x4 pose; got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise PerceptionError("T_world_guess rotation is not a proper rotation (R^T R != I or det < 0); "
                              "orthonormalise it or pass None")
    return T
