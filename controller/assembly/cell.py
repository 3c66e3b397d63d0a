"""``AssembledCell``: every device of the cell behind its interface, arms behind ``SafeArm``,
as the supervisor and its phases use them; the real cell and the simulated one alike.

What the supervisor asks of it (``controller.supervisor.CellDevices``): connect everything,
report every device's health at the watch rate, stop both arms at once, go home after a
stop or abort, and close everything (idempotent, also after a failed start).
"""

import threading
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from controller.safety import SafeArm
from core.errors import CellError
from drivers.interfaces import Gripper, Health, RGBDCamera, TactileSensor

HOME_SPEED_SCALE = 0.3
HOME_TIMEOUT_S = 30.0


def home_arms(arms, homes: dict) -> None:
    """Each connected arm to its home joints, in order (the UR5 first: it is the one near the objects)."""
    errors = []
    for arm in arms:
        try:
            if arm.connected:
                arm.move_joints(homes[arm.name], speed_scale=HOME_SPEED_SCALE, timeout_s=HOME_TIMEOUT_S)
        except Exception as exc:  # noqa: BLE001 - home what can be homed, report the rest
            errors.append(f"{arm.name}: {exc}")
    if errors:
        raise CellError("safe home incomplete: " + "; ".join(errors))


@dataclass
class AssembledCell:
    """The devices; ``homes`` are the arms' safe joint positions (rad); ``extra_health`` adds
    checks of things that are not devices (owned child processes)."""

    ur5: SafeArm
    panda: SafeArm
    gripper: Gripper
    tactile: list[TactileSensor]
    camera: RGBDCamera
    homes: dict[str, np.ndarray]
    extra_health: dict[str, Callable[[], Health]] = field(default_factory=dict)
    on_close: list[Callable[[], None]] = field(default_factory=list)
    _closed: bool = False
    _lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def devices(self) -> list:
        return [self.ur5, self.panda, self.gripper, *self.tactile, self.camera]

    def start(self) -> None:
        """Connect every device in order; a failure closes what was opened and raises."""
        current = None
        try:
            for current in self.devices:
                if not current.connected:
                    current.connect()
            for current in self.tactile:
                if hasattr(current, "start") and not getattr(current, "started", False):
                    current.start()  # background reading and the unloaded baseline
        except Exception as exc:
            raise CellError(f"cell start failed at {current.name}: {exc}") from exc

    def health(self) -> dict[str, Health]:
        out = {}
        for device in self.devices:
            try:
                out[device.name] = device.health()
            except Exception as exc:  # noqa: BLE001 - a health query that fails is itself a fault
                out[device.name] = Health(False, "error", f"{type(exc).__name__}: {exc}")
        for name, check in self.extra_health.items():
            out[name] = check()
        return out

    def recover(self) -> None:
        """Reconnect every device whose health is bad; the tactile streams restart with a new baseline."""
        errors = []
        for device in self.devices:
            try:
                if not device.health().ok:
                    device.reconnect()
            except Exception as exc:  # noqa: BLE001 - try every device, report what stays down
                errors.append(f"{device.name}: {exc}")
        if errors:
            raise CellError("recovery incomplete: " + "; ".join(errors))

    def stop_motion(self) -> None:
        """Both arms' ``stop()`` (straight to their controllers); an error on one still stops the other."""
        errors = []
        for arm in (self.ur5, self.panda):
            try:
                if arm.connected:
                    arm.stop()
            except Exception as exc:  # noqa: BLE001
                errors.append(f"{arm.name}: {exc}")
        if errors:
            raise CellError("stop failed: " + "; ".join(errors))

    def safe_home(self) -> None:
        home_arms((self.ur5, self.panda), self.homes)

    def sim_time_s(self) -> float | None:
        return None  # real devices: robot time is wall time

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
        for device in reversed(self.devices):
            try:
                if device.connected:
                    device.close()
            except Exception:  # noqa: BLE001 - closing must reach every device and owned process
                pass
        for hook in self.on_close:
            hook()
