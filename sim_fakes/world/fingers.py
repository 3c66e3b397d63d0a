"""Fake tactile fingers: taxel readings from the finger pads' contact with the world.

The load on each taxel comes from ``pads.py`` (pressure on sampled face points, shear
from friction, spread over neighbouring taxels by the elastomer's kernel), then
saturates softly at the sensor's limit (``F_sat tanh(|F| / F_sat)``: 3 N per XELA
cell, 15 N per Contactile pillar). The reading is produced in the device's units,
as the real sensor sends it: per taxel a rest value (XELA: 0x8000 counts plus a
per-taxel offset; Contactile: a small offset in N), a slow random-walk drift in
simulated time, the load in sensor-local axes times the counts-per-newton factor,
and Gaussian noise. ``latest()`` turns that into forces and normalised values with
the same ``TaxelNormaliser`` the real drivers use, so baseline errors and drift
show as they would. ``bias()`` takes the K-sample baseline and refuses a loaded sensor.
"""

from typing import Callable

import numpy as np

from config.hand_geometry import taxel_layout
from config.schema import FingerGeometry, TactileSensorConfig
from config.simulation_models import TaxelModel
from core.errors import DeviceError, DeviceTimeout
from core.transforms import apply, rotate
from drivers.interfaces import Health, TactileFrame, TactileSensor
from perception.tactile.normalise import SENSOR_UNITS, finger_to_sensor, normaliser_for
from sim_fakes.world.clock import SimClock
from sim_fakes.world.pads import kernel_weights, pad_load, pad_samples
from sim_fakes.world.world import World

XELA_REST_COUNTS = 0x8000
START_BASELINE_SAMPLES = 20  # the drivers take a baseline when streaming starts; so does the fake


class SimTactileSensor(TactileSensor):
    """One simulated taxel array; ``finger_pose`` gives T_world_finger at the time of reading."""

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, world: World,
                 finger_pose: Callable[[], np.ndarray], clock: SimClock, *,
                 stiffness_n_per_m: float = 2000.0, noise_n: float = 0.01, seed: int = 0,
                 model: TaxelModel | None = None, friction: float = 0.8,
                 skip: Callable[[], tuple[str, ...]] = lambda: ()):
        super().__init__(config.name)
        self.config, self.world, self.finger_pose, self.clock = config, world, finger_pose, clock
        self.layout = taxel_layout(config, finger)
        self.model = model or TaxelModel()
        self.stiffness, self.noise, self.friction, self.skip = stiffness_n_per_m, noise_n, friction, skip
        self._rng = np.random.default_rng(seed)
        faces = tuple(dict.fromkeys(p.face for p in config.pads))
        self._samples = pad_samples(finger, self.model.sample_pitch_m, faces)
        pitch = np.mean([p.pitch_m for p in config.pads])
        self._k_sample = stiffness_n_per_m * self._samples.area_m2 / pitch ** 2
        self._kernel = kernel_weights(self.layout, config.pads, self._samples, self.model.kernel_sigma_m)
        self.units = SENSOR_UNITS[config.kind]
        self.normaliser = normaliser_for(config, self.units)
        self._scale = np.asarray(config.counts_per_n, float) if self.units == "counts" else np.ones(3)
        self._saturation = self.model.saturation_n[config.kind]
        rest = XELA_REST_COUNTS if self.units == "counts" else 0.0
        self._rest = rest + self._rng.normal(0.0, self.model.baseline_sigma[config.kind], (self.layout.count, 3))
        self._drift = np.zeros((self.layout.count, 3))
        self._drift_t_ns = clock.now_ns()
        self._running = False
        self._seq = 0

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        self._running = False

    def _health(self) -> Health:
        state = "streaming" if self._running else "idle"
        return Health(ok=True, state=state, counters={"frames": self._seq, "dropped": 0, "corrupt": 0, "late": 0})

    def start(self) -> None:
        self.require_connected()
        self._running = True
        if not self.normaliser.fitted:
            self.normaliser.fit(np.stack([self.raw_reading() for _ in range(START_BASELINE_SAMPLES)]))

    def stop(self) -> None:
        self._running = False

    def contact_forces(self) -> np.ndarray:
        """Noise-free taxel forces (N,3, newtons, finger frame) at the current finger pose, saturated."""
        load = pad_load(self.world, self.finger_pose(), self._samples, k_sample=self._k_sample,
                        friction=self.friction, skip=self.skip())
        forces = self._kernel @ load.forces
        size = np.linalg.norm(forces, axis=1, keepdims=True)
        return forces * (self._saturation * np.tanh(size / self._saturation) / np.maximum(size, 1e-12))

    def raw_reading(self) -> np.ndarray:
        """One reading in device units (sensor-local axes): rest + drift + load x scale + noise."""
        now = self.clock.now_ns()
        dt = max(now - self._drift_t_ns, 0) / 1e9
        self._drift_t_ns = now
        if dt > 0:
            self._drift += self._rng.normal(0.0, self.model.drift_per_sqrt_s[self.config.kind] * np.sqrt(dt),
                                            self._drift.shape)
        load = finger_to_sensor(self.normaliser.rotations, self.contact_forces())
        noise = self._rng.normal(0.0, self.noise, load.shape)
        return self._rest + self._drift + (load + noise) * self._scale

    def bias(self, *, samples: int = 100, timeout_s: float = 2.0) -> None:
        """Average ``samples`` readings as the baseline; refuses when something already presses."""
        self.require_connected()
        loaded = np.linalg.norm(self.contact_forces(), axis=1).max()
        if loaded > 5 * max(self.noise, 1e-3):
            raise DeviceError(f"{self.name}: cannot bias while a taxel is loaded "
                              f"(max {loaded:.3f} N); move the finger clear first")
        self.normaliser.fit(np.stack([self.raw_reading() for _ in range(samples)]))

    def latest(self, max_age_s: float | None = None) -> TactileFrame:
        self.require_connected()
        if not self._running:
            raise DeviceTimeout(f"{self.name}: not streaming; call start() first")
        forces, normalised = self.normaliser(self.raw_reading())
        self._seq += 1
        return TactileFrame(self.clock.now_ns(), self.name, self._seq, forces, normalised)

    def world_taxels(self) -> tuple[np.ndarray, np.ndarray]:
        """Taxel positions and normals in the world frame at the current finger pose."""
        T = self.finger_pose()
        return apply(T, self.layout.positions), rotate(T, self.layout.normals)
