"""The fake UR controller's state: robot, safety and program modes, registers, outputs.

No sockets here: the server feeds input packages in and packs outputs out. Codes
are the controller's own (UR RTDE guide); the driver has its independent table in
``drivers/ur5/codes.py``, so a mismatch between the two shows up in tests.
"""

import time

import numpy as np

from core.transforms import T_to_rotvec
from config.ur_models import ur_model
from planning.kinematics import load_ur5
from sim_fakes.ur5.rtde_wire import register_of
from sim_fakes.ur5.motion import MotionFault, UR5Motion
from sim_fakes.ur5.script import ControlScript, Registers

# robot_mode, safety_mode and runtime_state codes this controller emits.
POWER_OFF, IDLE, RUNNING = 3, 5, 7
NORMAL, PROTECTIVE_STOP, ROBOT_EMERGENCY_STOP = 1, 3, 7
STOPPED, PLAYING = 1, 2
JOINT_RUNNING = 253
# safety_status_bits per safety mode (bit 10: stopped due to safety).
SAFETY_BITS = {1: 1 << 0, 2: 1 << 1, 3: (1 << 2) | (1 << 10), 5: (1 << 4) | (1 << 10),
               6: (1 << 5) | (1 << 7) | (1 << 10), 7: (1 << 6) | (1 << 7) | (1 << 10),
               8: (1 << 8) | (1 << 10), 9: (1 << 9) | (1 << 10)}
UR5_HOME = (np.pi / 2, -1.9, 1.9, -1.57, -1.5708, 0.0)  # the simulated cell's UR5 home


REPRESS_N = 5.0  # with an external force: how much harder a press must get to stop the arm again


class FakeURController:
    """A kinematic UR5 behind a PolyScope-5-like controller, advanced by ``tick()``."""

    def __init__(self, q0=UR5_HOME, *, model: str = "ur5e", pstop_unlock_delay_s: float = 5.0, contact=None,
                 protective_stop_force_n: float = 50.0, contact_every: int = 5, time_scale: float = 1.0,
                 external_contact: bool = False, force_error=None):
        """``model`` (config/ur_models.py) sets the tick (its RTDE rate), versions and kinematics.
        ``contact(q)`` (optional) returns the contact force on the arm (N, base frame) at ``q``,
        judged every ``contact_every`` ticks: above ``protective_stop_force_n`` it protective-stops,
        as the real controller's force limit does, and ``actual_TCP_force`` reports it.
        ``external_contact``: the force is set from outside (``external_force``, N, base frame; the
        fault port's ``force``) and judged every tick: the world is mirrored in another process.
        ``time_scale`` (> 0): simulated robot seconds per wall second; the arm moves that much
        per tick while the RTDE stream keeps the model's wall-clock rate. ``force_error``
        (``sim_fakes.world.force_reading.TCPForceError``): what ``actual_TCP_force`` reports on top
        of the contact force (the estimate's noise and offset); None: the force itself."""
        if not 0 < time_scale <= 50:
            raise ValueError(f"time_scale={time_scale}: give a factor in (0, 50]")
        self.time_scale = float(time_scale)
        self.arm = ur_model(model)
        self.dt, self.version = 1.0 / self.arm.max_rtde_hz, self.arm.controller_version
        self.external_force = np.zeros(3) if external_contact else None
        if external_contact:
            contact, contact_every = (lambda q: self.external_force), 1
        self.contact, self.pstop_force_n, self.contact_every = contact, float(protective_stop_force_n), contact_every
        self.tcp_force = np.zeros(3)
        self.force_error = force_error
        self.model = load_ur5(model=model)
        self.remote_control = True  # the pendant's Remote/Local mode (dashboard `is in remote control`)
        self.motion = UR5Motion(self.model, q0, self.dt * self.time_scale)
        self.regs = Registers()
        self.robot_mode, self.safety_mode, self.runtime_state = RUNNING, NORMAL, STOPPED
        self.script: ControlScript | None = None
        self.program_name = ""
        self.ticks = 0
        self.pstop_unlock_delay_s = pstop_unlock_delay_s
        self._pstop_ns = 0
        self.events: list[str] = []  # what happened, for the fault channel's "state" answer
        self.counters = {"protective_stops": 0, "programs_started": 0, "watchdog_trips": 0, "input_packages": 0}

    # -- time ------------------------------------------------------------------------
    @property
    def timestamp(self) -> float:
        """Controller time (s) since start; advances only while the controller runs."""
        return self.ticks * self.dt

    def tick(self, now_ns: int) -> None:
        self.ticks += 1
        if self.script is not None:
            self.script.tick(now_ns)
        try:
            self.motion.step()
        except MotionFault as e:
            self.protective_stop(str(e))
        if self.contact is not None and self.ticks % self.contact_every == 0:
            self._judge_contact()
        if self.script is not None:
            self.script.after_motion()

    def reported_tcp_force(self) -> np.ndarray:
        """``actual_TCP_force``'s force part (N, base frame): the contact force as the controller estimates it."""
        return self.tcp_force if self.force_error is None else self.force_error.apply(self.tcp_force)

    def _judge_contact(self) -> None:
        before = float(np.linalg.norm(self.tcp_force))
        self.tcp_force = np.array(self.contact(self.motion.q), float)  # a copy: the source may be updated in place
        force = float(np.linalg.norm(self.tcp_force))
        if self.external_force is not None and before > self.pstop_force_n and force <= before + REPRESS_N:
            # An external force is a report of the last mirrored pose: once stopped and unlocked the arm
            # may back away from a contact that still reads high; only a harder press stops it again.
            return
        if force > self.pstop_force_n and self.safety_mode == NORMAL:
            self.protective_stop(f"contact force {force:.1f} N above the {self.pstop_force_n:.0f} N force limit")

    # -- inputs ----------------------------------------------------------------------
    def apply_inputs(self, values: dict, now_ns: int) -> None:
        """Write one input data package into the registers; it kicks the script's watchdog."""
        self.counters["input_packages"] += 1
        offset = self.script.offset if self.script else 0
        for name, value in values.items():
            reg = register_of(name)
            if reg is None:
                continue
            _, kind, index = reg
            if kind == "int":
                self.regs.in_int[index] = value
            elif kind == "double":
                self.regs.in_double[index] = value
            elif value:
                self.regs.in_bits |= 1 << index
            else:
                self.regs.in_bits &= ~(1 << index)
        if self.script is not None and f"input_int_register_{offset}" in values:
            self.script.kick(now_ns)

    # -- programs -----------------------------------------------------------------------
    def upload_script(self, text: str) -> str:
        """Run an uploaded program; only ``rtde_control`` is emulated, others end at once."""
        if self.robot_mode != RUNNING or self.safety_mode != NORMAL:
            return self._log("program refused: robot is not running in normal safety mode")
        name = text.split("def ", 1)[1].split("(", 1)[0].strip() if "def " in text else "program"
        if self.script is not None:
            self.end_program("replaced by a new program")
        self.program_name = name
        self.counters["programs_started"] += 1
        if name != "rtde_control":
            return self._log(f"program {name} ran (not emulated)")
        self.script = ControlScript(self.regs, self.motion, self.protective_stop, self.end_program,
                                    offset=_register_offset(text))
        self.runtime_state = PLAYING
        return self._log(f"program {name} started (register offset {self.script.offset})")

    def end_program(self, reason: str) -> None:
        if self.script is not None:
            self.counters["watchdog_trips"] += self.script.watchdog_trips
        self.script = None
        self.runtime_state = STOPPED
        if self.motion.mode in ("servo", "speed", "movej", "movel"):
            self.motion.stop(4.0)
        self._log(f"program stopped: {reason}")

    # -- safety -------------------------------------------------------------------------
    def protective_stop(self, reason: str) -> None:
        self.motion.halt()
        self.safety_mode = PROTECTIVE_STOP
        self._pstop_ns = time.monotonic_ns()
        self.counters["protective_stops"] += 1
        self.end_program(f"protective stop: {reason}")

    def unlock_protective_stop(self) -> tuple[bool, str]:
        if self.safety_mode != PROTECTIVE_STOP:
            return False, "Cannot unlock protective stop, robot is not protective stopped"
        if time.monotonic_ns() - self._pstop_ns < self.pstop_unlock_delay_s * 1e9:
            return False, ("Cannot unlock protective stop until 5s after occurrence. "
                           "Always inspect cause of protective stop before unlocking")
        self.safety_mode = NORMAL
        self._log("protective stop unlocked")
        return True, "Protective stop releasing"

    def emergency_stop(self) -> None:
        self.motion.halt()
        self.safety_mode, self.robot_mode = ROBOT_EMERGENCY_STOP, POWER_OFF
        self.end_program("emergency stop pressed")

    def release_emergency_stop(self) -> None:
        if self.safety_mode == ROBOT_EMERGENCY_STOP:
            self.safety_mode = NORMAL
            self._log("emergency stop released; robot is powered off")

    def power(self, on: bool) -> None:
        """Dashboard power on (to IDLE, brakes held) or off."""
        if on:
            if self.safety_mode == NORMAL and self.robot_mode == POWER_OFF:
                self.robot_mode = IDLE
            return
        self.motion.halt()
        if self.script is not None:
            self.end_program("powered off")
        self.robot_mode = POWER_OFF

    def brake_release(self) -> None:
        if self.robot_mode == IDLE:
            self.robot_mode = RUNNING

    # -- outputs ------------------------------------------------------------------------
    def output(self, name: str):
        getter = OUTPUTS.get(name)
        if getter is not None:
            return getter(self)
        reg = register_of(name)
        if reg is None:
            return _ZERO_BY_NAME.get(name, 0)
        direction, kind, i = reg
        if kind == "bit":
            bits = self.regs.out_bits if direction == "output" else self.regs.in_bits
            return bool(bits >> i & 1)
        bank = {"int": (self.regs.out_int, self.regs.in_int),
                "double": (self.regs.out_double, self.regs.in_double)}[kind]
        return bank[0 if direction == "output" else 1][i]

    def status(self) -> dict:
        """A JSON-able summary for tests and operators."""
        m = self.motion
        return {"timestamp": self.timestamp, "q": m.q.tolist(), "dq": m.dq.tolist(), "target_q": m.target_q.tolist(),
                "motion": m.mode, "robot_mode": self.robot_mode, "safety_mode": self.safety_mode,
                "runtime_state": self.runtime_state, "program": self.program_name,
                "watchdog_hz": self.script.watchdog_hz if self.script else 0.0,
                "commands": dict(self.script.commands_seen) if self.script else {},
                "counters": dict(self.counters), "events": self.events[-20:]}

    def _log(self, text: str) -> str:
        self.events.append(f"{self.timestamp:.3f} {text}")
        del self.events[:-200]
        return text


def _register_offset(script: str) -> int:
    """The offset ur_rtde injects after ``global reg_offset_int =`` (0 or 24)."""
    marker = "reg_offset_int ="
    if marker not in script:
        return 0
    tail = script.split(marker, 1)[1].split("\n", 1)[0]
    digits = "".join(ch for ch in tail if ch.isdigit())
    return int(digits) if digits else 0


def _safety_bits(c: FakeURController) -> int:
    return SAFETY_BITS.get(c.safety_mode, 1 << 9)


def _status_bits(c: FakeURController) -> int:
    powered = c.robot_mode in (4, IDLE, RUNNING)
    return int(powered) | (int(c.runtime_state == PLAYING) << 1)


def _tcp_speed(c: FakeURController) -> list:
    return (c.model.jacobian(c.motion.q) @ c.motion.dq).tolist()


_Z6 = (0.0,) * 6
OUTPUTS = {
    "timestamp": lambda c: c.timestamp,
    "actual_q": lambda c: c.motion.q.tolist(),
    "actual_qd": lambda c: c.motion.dq.tolist(),
    "target_q": lambda c: c.motion.target_q.tolist(),
    "target_qd": lambda c: c.motion.dq.tolist(),
    "actual_TCP_pose": lambda c: T_to_rotvec(c.model.fk(c.motion.q)).tolist(),
    "target_TCP_pose": lambda c: T_to_rotvec(c.model.fk(c.motion.target_q)).tolist(),
    "actual_TCP_speed": _tcp_speed,
    "actual_TCP_force": lambda c: (*c.reported_tcp_force().tolist(), 0.0, 0.0, 0.0),
    "target_TCP_speed": _tcp_speed,
    "robot_mode": lambda c: c.robot_mode,
    "safety_mode": lambda c: c.safety_mode,
    "safety_status": lambda c: c.safety_mode,
    "runtime_state": lambda c: c.runtime_state,
    "robot_status_bits": _status_bits,
    "safety_status_bits": _safety_bits,
    "joint_mode": lambda c: (JOINT_RUNNING if c.robot_mode == RUNNING else 236,) * 6,
    "speed_scaling": lambda c: 1.0,
    "target_speed_fraction": lambda c: 1.0,
    "actual_execution_time": lambda c: 0.3,
    "actual_main_voltage": lambda c: 48.0,
    "actual_robot_voltage": lambda c: 48.0 if c.robot_mode != POWER_OFF else 0.0,
    "actual_robot_current": lambda c: 0.5,
    "joint_temperatures": lambda c: (32.0,) * 6,
    "actual_joint_voltage": lambda c: (47.5,) * 6,
    "payload": lambda c: 1.4,
    "output_bit_registers0_to_31": lambda c: c.regs.out_bits & 0xFFFFFFFF,
    "output_bit_registers32_to_63": lambda c: (c.regs.out_bits >> 32) & 0xFFFFFFFF,
    "input_bit_registers0_to_31": lambda c: c.regs.in_bits & 0xFFFFFFFF,
    "input_bit_registers32_to_63": lambda c: (c.regs.in_bits >> 32) & 0xFFFFFFFF,
}
# Variables this fake reports as zero vectors (no force sensing, no currents).
_ZERO_BY_NAME = {n: _Z6 for n in ("target_qdd", "actual_qdd", "target_current", "target_moment", "actual_current",
                                  "actual_current_window", "joint_control_output",
                                  "ft_raw_wrench", "payload_inertia", "actual_current_as_torque")}
_ZERO_BY_NAME.update({n: (0.0, 0.0, 0.0) for n in ("actual_tool_accelerometer", "payload_cog",
                                                    "elbow_position", "elbow_velocity")})
_ZERO_BY_NAME.update({n: 0.0 for n in ("actual_momentum", "standard_analog_input0", "standard_analog_input1",
                                      "standard_analog_output0", "standard_analog_output1", "io_current",
                                      "tool_analog_input0", "tool_analog_input1", "tool_output_current",
                                      "tool_temperature", "tcp_force_scalar")})
