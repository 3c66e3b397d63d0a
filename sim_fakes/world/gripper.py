"""A fake Robotiq 2F-140: parallel jaws that travel at the commanded speed in
simulated time and stop, reporting an object, when both inner faces touch it."""

from typing import Callable

import numpy as np

from config.hand_geometry import T_gripper_finger, finger_box
from config.schema import GripperConfig
from core.errors import DeviceError, SafetyStop
from core.transforms import apply
from drivers.interfaces import Gripper, GripperStatus, Health, ObjectDetection
from sim_fakes.world.clock import SimClock
from sim_fakes.world.world import World

STEP_M = 0.0005  # jaw travel per contact check: finer than any taxel pitch
FACE_SAMPLES = 5  # inner-face probe grid per side


class SimGripper(Gripper):
    """``gripper_pose`` gives T_world_gripper (the UR5 flange times T_tool0_gripper)."""

    def __init__(self, config: GripperConfig, world: World, gripper_pose: Callable[[], np.ndarray],
                 clock: SimClock, name: str = "sim_gripper"):
        super().__init__(name)
        self.config, self.world, self.gripper_pose, self.clock = config, world, gripper_pose, clock
        self.stroke_m = config.stroke_m
        self.width_m = config.stroke_m
        self._activated = False
        self._detection = ObjectDetection.AT_POSITION
        half, centre = finger_box(config)
        g = np.linspace(-1, 1, FACE_SAMPLES)
        xx, zz = np.meshgrid(g * half[0] * 0.9, g * half[2] * 0.9)
        self._face = np.column_stack([xx.ravel(), np.zeros(xx.size), zz.ravel()])

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        pass

    def _health(self) -> Health:
        return Health(ok=True, state="activated" if self._activated else "not activated")

    def T_world_finger(self, finger: str) -> np.ndarray:
        return self.gripper_pose() @ T_gripper_finger(self.config, finger, self.width_m)

    def activate(self, *, timeout_s: float = 5.0) -> GripperStatus:
        self.require_connected()
        # The real 2F-140 sweeps fully open and closed on activation: about 2 x stroke / speed.
        self.clock.advance(2 * self.stroke_m / self.config.max_speed_m_s)
        self._activated, self.width_m = True, self.stroke_m
        return self.status()

    def _face_touching(self, finger: str) -> bool:
        sdf, _ = self.world.signed_distance(apply(self.T_world_finger(finger), self._face))
        return bool(sdf.min() <= 0.0)

    def move(self, width_m: float, speed_m_s: float, force_n: float, *, wait: bool = True,
             timeout_s: float = 5.0) -> GripperStatus:
        self.require_connected()
        if not self._activated:
            raise DeviceError(f"{self.name}: not activated; call activate() first")
        for field, value, hi in (("width_m", width_m, self.stroke_m), ("speed_m_s", speed_m_s, self.config.max_speed_m_s),
                                 ("force_n", force_n, self.config.max_force_n)):
            if not 0.0 <= value <= hi:
                raise SafetyStop(f"{self.name}: {field}={value} outside [0, {hi}]; command within the gripper limits")
        direction = np.sign(width_m - self.width_m)
        self._detection = ObjectDetection.AT_POSITION
        while abs(width_m - self.width_m) > 1e-9:
            step = min(STEP_M, abs(width_m - self.width_m))
            self.width_m += direction * step
            self.clock.advance(step / max(speed_m_s, 1e-3))
            if direction < 0 and self._face_touching("left") and self._face_touching("right"):
                self._detection = ObjectDetection.CONTACT_CLOSING
                break
        return self.status()

    def status(self) -> GripperStatus:
        self.require_connected()
        return GripperStatus(self.clock.now_ns(), self._activated, float(self.width_m), self._detection)
