"""A fake Robotiq 2F-140: parallel jaws in simulated time that squeeze, hold and carry.

Closing, the jaws travel at the commanded speed (0.5 mm steps in free air, 0.05 mm
once a pad touches, but never shorter than the free jaw's clearance to the nearest object,
up to 5 mm; once both press, steps that close 80 % of the remaining force by the
measured squeeze stiffness, never below 0.05 mm) and stop when the pads' contact force (``pads.py``, over the
whole inner faces, so a thin rod between taxel rows counts) reaches the commanded
force on both fingers: they stop on the object's real surface, sunk in by the pads'
compliance, and report ``CONTACT_CLOSING``. A jaw pressing alone pushes the object
along. The squeezed object is held when the friction of both pads
(``2 x pad_friction x force``) carries its weight; a held object then moves rigidly
with the gripper (``follow()`` runs after every arm step) until the jaws open, when
it is set down straight below. A weak grasp slips: the object stays where it is, and
once the pads lose it the jaws close on to the commanded width (``AT_POSITION``).
"""

from typing import Callable

import numpy as np

from config.hand_geometry import T_gripper_finger
from config.schema import GripperConfig
from core.errors import DeviceError, SafetyStop
from core.transforms import apply, invert
from drivers.interfaces import Gripper, GripperStatus, Health, ObjectDetection
from sim_fakes.world.clock import SimClock
from sim_fakes.world.pads import pad_load, pad_samples
from sim_fakes.world.physics import G, mass_kg, release_dependents
from sim_fakes.world.world import World

STEP_M = 0.0005  # jaw travel per check in free air
CONTACT_STEP_M = 0.00005  # once a pad touches: the pads' compliance is resolved to 0.05 mm
PAD_PITCH_M = 0.002
GAP_STEP_MAX_M = 0.005  # largest jump of a free jaw towards the object its clearance allows


class SimGripper(Gripper):
    """``gripper_pose`` gives the true T_world_gripper (the UR5 flange times the true mount)."""

    def __init__(self, config: GripperConfig, world: World, gripper_pose: Callable[[], np.ndarray],
                 clock: SimClock, name: str = "sim_gripper", *, pad_stiffness_n_per_m: float = 2000.0,
                 taxel_pitch_m: float = 0.0047, friction: float = 0.8, density_kg_m3: float = 500.0):
        super().__init__(name)
        self.config, self.world, self.gripper_pose, self.clock = config, world, gripper_pose, clock
        self.stroke_m = config.stroke_m
        self.width_m = config.stroke_m
        self.friction, self.density = friction, density_kg_m3
        self._activated = False
        self._detection = ObjectDetection.AT_POSITION
        self._samples = pad_samples(config.finger, PAD_PITCH_M, ("inner",))
        self._k_sample = pad_stiffness_n_per_m * self._samples.area_m2 / taxel_pitch_m ** 2
        self._target_w, self._force_n = self.stroke_m, 0.0
        self.squeezed: str | None = None  # the object between the jaws
        self.held: str | None = None  # ... when the grasp carries it
        self._T_gripper_object: np.ndarray | None = None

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

    def jaw_forces(self) -> tuple[float, float, int]:
        """Normal force (N) on the left and right inner pads and the object they press most (-1: none)."""
        forces, owners = [], []
        for finger in ("left", "right"):
            load = pad_load(self.world, self.T_world_finger(finger), self._samples, k_sample=self._k_sample,
                            friction=self.friction)
            forces.append(float(np.clip(-load.forces[:, 1], 0, None).sum()))  # pressing into the inner face (-y)
            owners.append(load.owner[load.owner >= 0])
        both = np.concatenate(owners)
        return forces[0], forces[1], int(np.bincount(both).argmax()) if both.size else -1

    def move(self, width_m: float, speed_m_s: float, force_n: float, *, wait: bool = True,
             timeout_s: float = 5.0) -> GripperStatus:
        self.require_connected()
        if not self._activated:
            raise DeviceError(f"{self.name}: not activated; call activate() first")
        for field, value, hi in (("width_m", width_m, self.stroke_m), ("speed_m_s", speed_m_s, self.config.max_speed_m_s),
                                 ("force_n", force_n, self.config.max_force_n)):
            if not 0.0 <= value <= hi:
                raise SafetyStop(f"{self.name}: {field}={value} outside [0, {hi}]; command within the gripper limits")
        if width_m > self.width_m:
            self._release()
        self._target_w, self._force_n, self._speed = float(width_m), float(force_n), max(speed_m_s, 1e-3)
        self._travel()
        return self.status()

    def _travel(self) -> None:
        """Move the jaws towards the target width until they get there or squeeze with the commanded force."""
        direction = np.sign(self._target_w - self.width_m)
        self._detection = ObjectDetection.AT_POSITION
        touching = False
        gap = None  # the free jaws' clearance to the nearest object (m), when one is free
        squeeze = None  # (width, the weaker jaw's force) of the last step with both pads pressed
        stiffness = None  # N per m of closing, measured from the last two such steps
        while abs(self._target_w - self.width_m) > 1e-9:
            step = CONTACT_STEP_M if touching else STEP_M
            if gap is not None:  # a jaw in free air cannot meet anything sooner than its clearance
                step = float(np.clip(gap, step, GAP_STEP_MAX_M))
            if stiffness is not None:  # both pads press: close 80 % of the remaining force at once
                step = float(np.clip(0.8 * (self._force_n - squeeze[1]) / stiffness, CONTACT_STEP_M, STEP_M))
            step = min(step, abs(self._target_w - self.width_m))
            self.width_m += direction * step
            self.clock.advance(step / self._speed)
            if direction > 0:
                continue
            left, right, owner = self.jaw_forces()
            touching = max(left, right) > 0
            weaker = min(left, right)
            free = [f for f, force in (("left", left), ("right", right)) if force <= 0]
            gap = min(self._clearance(f) for f in free) if free else None
            if weaker > 0:
                if squeeze is not None and weaker > squeeze[1] and squeeze[0] > self.width_m:
                    stiffness = (weaker - squeeze[1]) / (squeeze[0] - self.width_m)
                squeeze = (self.width_m, weaker)
            else:
                squeeze = stiffness = None
            if min(left, right) >= max(self._force_n, 1e-3) and owner >= 0:
                self._detection = ObjectDetection.CONTACT_CLOSING
                self._grip(self.world.objects[owner], min(left, right))
                return
            if owner >= 0 and max(left, right) >= self._force_n and min(left, right) == 0:
                self._push_along(owner, step, left > 0)
        self.squeezed = None

    def _clearance(self, finger: str) -> float:
        """Distance (m) from the finger's inner face to the nearest object; 0 once it touches."""
        face = apply(self.T_world_finger(finger), self._samples.points)
        return max(float(self.world.signed_distance(face)[0].min()), 0.0)

    def _push_along(self, owner: int, step: float, by_left: bool) -> None:
        """One jaw alone on a light object pushes it towards the other jaw by the jaw step."""
        obj = self.world.objects[owner]
        if obj.role == "table":
            return
        y = self.gripper_pose()[:3, 1] * (-1.0 if by_left else 1.0) * step / 2
        T = obj.T_world_object.copy()
        T[:3, 3] += y
        self.world.set_pose(obj.name, T)

    def _grip(self, obj, force_n: float) -> None:
        self.squeezed = obj.name
        if obj.role == "table":
            return
        if 2 * self.friction * force_n >= mass_kg(obj, self.density) * G:
            self.held = obj.name
            self._T_gripper_object = invert(self.gripper_pose()) @ obj.T_world_object
            kind, _, on = obj.relation.partition(":")
            if kind in ("resting_on", "leaning_on"):  # lifted off: it no longer rests on that (nor falls with it)
                obj.relation = f"lifted_from:{on}"
            release_dependents(self.world, obj)

    def follow(self) -> None:
        """After an arm step: a held object moves with the jaws; a slipping one stays and may be lost."""
        if self.held is not None:
            self.world.set_pose(self.held, self.gripper_pose() @ self._T_gripper_object)
        elif self.squeezed is not None and self._detection == ObjectDetection.CONTACT_CLOSING:
            left, right, _ = self.jaw_forces()
            if min(left, right) < 1e-3:  # the object slipped out: the jaws close on to the target
                self.squeezed = None
                self._travel()

    def _release(self) -> None:
        if self.held is not None:
            obj = self.world.object(self.held)
            T = obj.T_world_object.copy()
            lo, _ = obj.world_bounds()
            T[2, 3] -= max(lo[2], 0.0)  # set down straight below (onto the table)
            self.world.set_pose(obj.name, T)
        self.held = self.squeezed = self._T_gripper_object = None

    def ignored_objects(self) -> tuple[str, ...]:
        """Objects the pads squeeze: not a collision for the arm's contact check."""
        return tuple(n for n in (self.squeezed, self.held) if n is not None)

    def status(self) -> GripperStatus:
        self.require_connected()
        return GripperStatus(self.clock.now_ns(), self._activated, float(self.width_m), self._detection)
