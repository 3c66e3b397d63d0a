"""Where the protocol fakes get their taxel forces: (N,3) newtons in the finger frame.

A force source is any callable returning the forces on a sensor's taxels now:
``SimTactileSensor.contact_forces`` (forces from the simulated world, so a
simulated touch becomes real bytes), or one of the scripted presses here for
tests and benchmarks. The force on a pressed taxel points into the finger
(``-normal``), as the simulated fingers report it.
"""

import threading
import time
from typing import Callable

import numpy as np

from config.hand_geometry import TaxelLayout

ForceSource = Callable[[], np.ndarray]


def no_contact(layout: TaxelLayout) -> ForceSource:
    zeros = np.zeros((layout.count, 3))
    return lambda: zeros


class ScriptedPress:
    """A press switched on and off by the caller (thread-safe)."""

    def __init__(self, layout: TaxelLayout, force_n: float = 0.5):
        self.layout, self.force_n = layout, force_n
        self._forces = np.zeros((layout.count, 3))
        self._lock = threading.Lock()

    def press(self, taxels, force_n: float | None = None) -> None:
        forces = np.zeros((self.layout.count, 3))
        taxels = np.asarray(taxels, int)
        forces[taxels] = -self.layout.normals[taxels] * (self.force_n if force_n is None else force_n)
        with self._lock:
            self._forces = forces

    def release(self) -> None:
        with self._lock:
            self._forces = np.zeros((self.layout.count, 3))

    def __call__(self) -> np.ndarray:
        with self._lock:
            return self._forces


class PeriodicPress:
    """Presses ``taxels`` for ``duty_s`` at the start of every ``period_s`` (monotonic clock).

    ``onset_ns(k)`` is when press k began, so a benchmark can time contact events
    against the moment the simulated contact started.
    """

    def __init__(self, layout: TaxelLayout, taxels, *, period_s: float = 0.05, duty_s: float = 0.02,
                 force_n: float = 0.5, t0_ns: int | None = None):
        self.layout, self.period_s, self.duty_s = layout, period_s, duty_s
        self.t0_ns = time.monotonic_ns() if t0_ns is None else t0_ns
        taxels = np.asarray(taxels, int)
        self._pressed = np.zeros((layout.count, 3))
        self._pressed[taxels] = -layout.normals[taxels] * force_n
        self._rest = np.zeros((layout.count, 3))

    def onset_ns(self, k: int) -> int:
        return self.t0_ns + int(k * self.period_s * 1e9)

    def __call__(self) -> np.ndarray:
        elapsed = time.monotonic_ns() - self.t0_ns
        if elapsed < 0:
            return self._rest
        phase = (elapsed / 1e9) % self.period_s
        return self._pressed if phase < self.duty_s else self._rest
