"""Fake tactile fingers: taxel forces from penetration into the world's meshes.

Each taxel is a point on its pad with an outward normal (finger frame, from
``config.hand_geometry``). Its normal force is ``stiffness * penetration``
where penetration is the depth of the taxel point inside the nearest object
(negative signed distance); the force on the sensor points into the finger
(``-normal``). Gaussian noise is added per axis. The normalised value is
``1 + |F| / force_ref_n``, so 1.0 is rest and tau_f = 1.1 is reached at
0.1 * force_ref_n newtons.
"""

from typing import Callable

import numpy as np

from config.hand_geometry import taxel_layout
from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import DeviceError, DeviceTimeout
from core.transforms import apply, rotate
from drivers.interfaces import Health, TactileFrame, TactileSensor
from sim_fakes.world.clock import SimClock
from sim_fakes.world.world import World


class SimTactileSensor(TactileSensor):
    """One simulated taxel array; ``finger_pose`` gives T_world_finger at the time of reading."""

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, world: World,
                 finger_pose: Callable[[], np.ndarray], clock: SimClock, *,
                 stiffness_n_per_m: float = 2000.0, noise_n: float = 0.01, seed: int = 0):
        super().__init__(config.name)
        self.config, self.world, self.finger_pose, self.clock = config, world, finger_pose, clock
        self.layout = taxel_layout(config, finger)
        self.stiffness, self.noise = stiffness_n_per_m, noise_n
        self._rng = np.random.default_rng(seed)
        self._offset = np.zeros((self.layout.count, 3))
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

    def stop(self) -> None:
        self._running = False

    def contact_forces(self) -> np.ndarray:
        """Noise-free taxel forces (N,3) in the finger frame at the current finger pose."""
        T_world_finger = self.finger_pose()
        points = apply(T_world_finger, self.layout.positions)
        sdf, _ = self.world.signed_distance(points)
        penetration = np.maximum(0.0, -sdf)
        return -self.layout.normals * (self.stiffness * penetration)[:, None]

    def bias(self, *, samples: int = 100, timeout_s: float = 2.0) -> None:
        """Average ``samples`` readings as the zero; refuses when something already presses."""
        self.require_connected()
        readings = np.stack([self._read_forces() for _ in range(samples)])
        if np.abs(readings.mean(axis=0)).max() > 5 * max(self.noise, 1e-3) + np.abs(self._offset).max():
            raise DeviceError(f"{self.name}: cannot bias while a taxel is loaded "
                              f"(max {np.abs(readings.mean(axis=0)).max():.3f} N); move the finger clear first")
        self._offset = readings.mean(axis=0)

    def _read_forces(self) -> np.ndarray:
        return self.contact_forces() + self._rng.normal(0.0, self.noise, (self.layout.count, 3))

    def latest(self, max_age_s: float | None = None) -> TactileFrame:
        self.require_connected()
        if not self._running:
            raise DeviceTimeout(f"{self.name}: not streaming; call start() first")
        forces = self._read_forces() - self._offset
        self._seq += 1
        normalised = 1.0 + np.linalg.norm(forces, axis=1) / self.config.force_ref_n
        return TactileFrame(self.clock.now_ns(), self.name, self._seq, forces, normalised)

    def world_taxels(self) -> tuple[np.ndarray, np.ndarray]:
        """Taxel positions and normals in the world frame at the current finger pose."""
        T = self.finger_pose()
        return apply(T, self.layout.positions), rotate(T, self.layout.normals)
