"""Per-taxel baseline and normalisation of tactile readings, per sensor type.

Every sensor reports, per taxel, three values along the taxel's own axes
(``sensor-local`` frame): x across the pad (the pad's column direction), z into
the pad (a press is positive z), y = z x x. The finger frame is the one of
``config.hand_geometry``. One normalisation serves both sensor types:

    delta_s = (value_s - baseline_s) * newtons_per_unit      (N, sensor-local)
    F_f     = R_finger_sensor @ delta_s                       (N, finger frame)
    normalised = 1 + |F_f| / force_ref_n

so 1.0 is rest and ``tau_f`` = 1.1 is reached at 0.1 * force_ref_n newtons,
exactly as the simulated fingers do it. Per type:

- XELA uSkin (raw 16-bit counts, resting near 0x8000): the rest value differs
  from taxel to taxel and drifts with temperature, so the baseline is the
  per-taxel, per-axis mean of K unloaded samples; the counts-to-newton factor is
  per axis (``counts_per_n``: the normal axis is stiffer than the shear axes).
  A ratio raw/baseline would make the threshold depend on the arbitrary rest
  offset, which is why the force magnitude is normalised instead.
- Contactile PapillArray: the controller already reports newtons and zeroes
  itself on its bias command; the K-sample software baseline removes what is
  left after the hardware bias (warm-up drift). Scale 1.

Invalid taxels (flagged by the driver, or non-finite) are set to rest (force
0, normalised 1.0): a broken reading can hide a contact but never invent one.
"""

from dataclasses import dataclass, field

import numpy as np

from config.schema import TactileSensorConfig
from core.errors import PerceptionError

SENSOR_UNITS = {"xela": "counts", "contactile": "newton"}

_NORMAL = {"inner": (0.0, 1.0, 0.0), "outer": (0.0, -1.0, 0.0), "tip": (0.0, 0.0, 1.0)}
_COLUMN_AXIS = {"inner": (1.0, 0.0, 0.0), "outer": (1.0, 0.0, 0.0), "tip": (0.0, 1.0, 0.0)}


def pad_rotation(face: str) -> np.ndarray:
    """R_finger_sensor (3x3) of a taxel on a pad face: columns are the sensor x, y, z axes."""
    z = -np.asarray(_NORMAL[face])
    x = np.asarray(_COLUMN_AXIS[face])
    return np.column_stack([x, np.cross(z, x), z])


def taxel_rotations(sensor: TactileSensorConfig) -> np.ndarray:
    """(N,3,3) R_finger_sensor per taxel, in the order of ``taxel_layout`` (pads in config order)."""
    return np.concatenate([np.repeat(pad_rotation(p.face)[None], p.rows * p.cols, axis=0) for p in sensor.pads])


def finger_to_sensor(rotations: np.ndarray, forces_finger: np.ndarray) -> np.ndarray:
    """(N,3) finger-frame vectors into each taxel's sensor-local axes."""
    return np.einsum("nji,nj->ni", rotations, forces_finger)


def sensor_to_finger(rotations: np.ndarray, values_sensor: np.ndarray) -> np.ndarray:
    """(N,3) sensor-local vectors into the finger frame."""
    return np.einsum("nij,nj->ni", rotations, values_sensor)


@dataclass
class TaxelNormaliser:
    """Baseline, scale and rotation of one sensor; call it on a raw (N,3) reading."""

    rotations: np.ndarray  # (N,3,3) R_finger_sensor
    newtons_per_unit: np.ndarray  # (3,) per sensor-local axis
    force_ref_n: float
    baseline: np.ndarray | None = field(default=None)  # (N,3) device units
    _baseline_ok: np.ndarray | None = field(default=None, repr=False)  # (N,) taxels with a finite baseline

    @property
    def count(self) -> int:
        return len(self.rotations)

    @property
    def fitted(self) -> bool:
        return self.baseline is not None

    def fit(self, samples: np.ndarray) -> None:
        """Baseline from K unloaded raw readings (K,N,3); non-finite entries are ignored."""
        samples = np.asarray(samples, float)
        if samples.ndim != 3 or samples.shape[1:] != (self.count, 3) or len(samples) == 0:
            raise PerceptionError(f"baseline needs (K,{self.count},3) samples with K >= 1, got {samples.shape}")
        finite = np.isfinite(samples)
        counts = finite.sum(axis=0)
        total = np.where(finite, samples, 0.0).sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.baseline = np.where(counts > 0, total / np.maximum(counts, 1), np.nan)
        self._baseline_ok = np.isfinite(self.baseline).all(axis=1)

    def __call__(self, values: np.ndarray, valid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Finger-frame forces (N,3) in newtons and the normalised value (N,) of one reading."""
        if self.baseline is None:
            raise PerceptionError("the tactile baseline is not taken yet; bias the sensor while unloaded")
        values = np.asarray(values, float)
        if values.shape != (self.count, 3):
            raise PerceptionError(f"expected a ({self.count},3) reading, got {values.shape}")
        ok = np.isfinite(values).all(axis=1) & self._baseline_ok
        if valid is not None:
            ok &= np.asarray(valid, bool)
        delta = (values - self.baseline) * self.newtons_per_unit  # NaN/inf only where ok is False
        if not ok.all():
            delta[~ok] = 0.0
        forces = sensor_to_finger(self.rotations, delta)
        return forces, 1.0 + np.sqrt(np.einsum("ij,ij->i", forces, forces)) / self.force_ref_n


def normaliser_for(sensor: TactileSensorConfig, units: str | None = None) -> TaxelNormaliser:
    """The normaliser of one configured sensor; ``units`` 'counts' or 'newton' (default: by kind)."""
    units = units or SENSOR_UNITS[sensor.kind]
    if units == "counts":
        scale = 1.0 / np.asarray(sensor.counts_per_n, float)
    elif units == "newton":
        scale = np.ones(3)
    else:
        raise PerceptionError(f"unknown tactile units {units!r}; expected 'counts' or 'newton'")
    return TaxelNormaliser(taxel_rotations(sensor), scale, sensor.force_ref_n)
