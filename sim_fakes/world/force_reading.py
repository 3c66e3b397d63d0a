"""The error on a simulated UR's TCP force estimate (RTDE ``actual_TCP_force``).

A UR estimates the external force on its tool from its joint currents (CB3) or its own
sensor (e-Series): a reading carries noise and an offset (a payload or mounting error).
Both simulated UR5s (the in-process arm and the fake controller) report the world's
contact force with this error on it, so that a force guard is tested against a reading
as rough as the real one, not against the exact contact force.
"""

import numpy as np


class TCPForceError:
    """Per-axis Gaussian noise (N, std) and a fixed offset of ``offset_n`` (N) in a direction the seed draws."""

    def __init__(self, noise_n: float, offset_n: float, seed: int):
        self._rng = np.random.default_rng(seed)
        direction = self._rng.normal(size=3)
        self.offset = float(offset_n) * direction / np.linalg.norm(direction)
        self.noise_n = float(noise_n)

    @classmethod
    def from_config(cls, contact, seed: int) -> "TCPForceError":
        """From ``simulation.contact`` (``ur5_force_noise_n``, ``ur5_force_offset_n``)."""
        return cls(contact.ur5_force_noise_n, contact.ur5_force_offset_n, seed)

    def apply(self, force) -> np.ndarray:
        """The reading of a true ``force`` (N, 3-vector)."""
        return np.asarray(force, float) + self.offset + self._rng.normal(0.0, self.noise_n, 3)
