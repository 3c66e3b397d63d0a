"""A fake Franka Hand for the Panda bridge's sim backend: jaws that travel in real
time at the commanded speed, stepped by the backend's control loop.

There are no objects between the Panda's jaws in the simulated cell (the Panda
carries the camera), so a grasp closes the jaws fully and, as libfranka's ``grasp``
judges it, succeeds when that final width lies within the tolerance of the target.
"""

import threading

from core.errors import DeviceError, DeviceTimeout

MAX_WIDTH_M = 0.08  # Franka Hand stroke
MAX_SPEED_M_S = 0.1
MAX_FORCE_N = 70.0  # continuous grasp force


class SimFrankaHand:
    """Jaw opening ``width_m`` (m); ``tick(dt)`` moves it towards the target."""

    def __init__(self):
        self.width_m, self.grasped = MAX_WIDTH_M, False
        self._target, self._speed = MAX_WIDTH_M, 0.0
        self._arrived = threading.Condition()

    def tick(self, dt: float) -> None:
        with self._arrived:
            if self.width_m == self._target:
                return
            step = self._speed * dt
            delta = self._target - self.width_m
            self.width_m = self._target if abs(delta) <= step else self.width_m + step * (1 if delta > 0 else -1)
            if self.width_m == self._target:
                self._arrived.notify_all()

    def command(self, action: str, width_m: float, speed_m_s: float, force_n: float, epsilon_m: float,
                timeout_s: float) -> dict:
        """Run one action and block until the jaws stop; reply fields for the bridge."""
        if action == "stop":
            with self._arrived:
                self._target = self.width_m
            return self._status()
        if action == "home":
            width_m, speed_m_s = MAX_WIDTH_M, MAX_SPEED_M_S
        elif action not in ("move", "grasp"):
            raise DeviceError(f"gripper action {action!r} is unknown; use home, move, grasp or stop")
        self._check(width_m, speed_m_s, force_n if action == "grasp" else 0.0)
        with self._arrived:
            self.grasped = False
            # A grasp closes until something stops the jaws: here nothing does.
            self._target, self._speed = (0.0 if action == "grasp" else width_m), speed_m_s
            if not self._arrived.wait_for(lambda: self.width_m == self._target, timeout_s):
                self._target = self.width_m
                raise DeviceTimeout(f"gripper {action} did not finish within {timeout_s} s; jaws stopped "
                                    f"at {self.width_m:.4f} m")
            if action == "grasp":
                self.grasped = abs(self.width_m - width_m) <= epsilon_m
        return self._status()

    def _status(self) -> dict:
        return {"width_m": self.width_m, "grasped": self.grasped}

    @staticmethod
    def _check(width_m: float, speed_m_s: float, force_n: float) -> None:
        if not 0.0 <= width_m <= MAX_WIDTH_M:
            raise DeviceError(f"gripper width {width_m} m is outside [0, {MAX_WIDTH_M}] m")
        if not 0.0 < speed_m_s <= MAX_SPEED_M_S:
            raise DeviceError(f"gripper speed {speed_m_s} m/s is outside (0, {MAX_SPEED_M_S}] m/s")
        if not 0.0 <= force_n <= MAX_FORCE_N:
            raise DeviceError(f"gripper force {force_n} N is outside [0, {MAX_FORCE_N}] N")
