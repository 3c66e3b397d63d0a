"""Input checks shared by the planning modules.

Planning input often comes from a sensor or a config file, so a bad value is a
cell fault, not a programming slip: it raises ``PlanningError`` naming the field
and the value, and the supervisor can hold the cell on it.
"""

import numpy as np

from core.errors import PlanningError


def as_vector(name: str, value, n: int) -> np.ndarray:
    """``value`` as a finite float64 array of length ``n``, or PlanningError."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise PlanningError(f"{name} must be {n} numbers, got {value!r}") from e
    if v.shape != (n,):
        raise PlanningError(f"{name} must have {n} values, got shape {v.shape}: {value!r}")
    if not np.isfinite(v).all():  # the index is looked up only on failure: this runs per IK call
        i = int(np.flatnonzero(~np.isfinite(v))[0])
        raise PlanningError(f"{name}[{i}] is {v[i]}; every value must be finite")
    return v


def as_positive_vector(name: str, value, n: int) -> np.ndarray:
    """Like ``as_vector`` but every entry must be > 0 (limits, step sizes)."""
    v = as_vector(name, value, n)
    if not (v > 0.0).all():
        i = int(np.flatnonzero(v <= 0.0)[0])
        raise PlanningError(f"{name}[{i}] is {v[i]}; limits must be > 0")
    return v


def as_positive(name: str, value) -> float:
    """A finite scalar > 0 (a distance, a time step), or PlanningError."""
    v = float(as_vector(name, [value], 1)[0])
    if v <= 0.0:
        raise PlanningError(f"{name} is {v}; it must be > 0")
    return v


def as_transform(name: str, T) -> np.ndarray:
    """A finite 4x4 rigid transform (orthonormal rotation, last row 0 0 0 1)."""
    M = np.asarray(T, dtype=float)
    if M.shape != (4, 4):
        raise PlanningError(f"{name} must be a 4x4 transform, got shape {M.shape}")
    if not np.isfinite(M).all():
        raise PlanningError(f"{name} contains NaN or inf: {M.tolist()}")
    R = M[:3, :3]
    # 1e-6 accepts poses that went through float32 or a quaternion round trip.
    # (Hand-rolled tests: np.allclose costs ~50 us, too much for IK inside a loop.)
    if np.abs(R.T @ R - _I3).max() > 1e-6 or _det3(R) < 0.0:
        raise PlanningError(f"{name} rotation is not a proper rotation: {R.tolist()}")
    if M[3, 0] != 0.0 or M[3, 1] != 0.0 or M[3, 2] != 0.0 or M[3, 3] != 1.0:
        raise PlanningError(f"{name} last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    return M


_I3 = np.eye(3)
_I3.flags.writeable = False


def _det3(R: np.ndarray) -> float:
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
