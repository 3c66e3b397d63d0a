"""The uploaded ``rtde_control`` script, emulated: its register handshake and commands.

ur_rtde writes a command id into ``input_int_register_0`` (+ the script's register
offset) and its arguments into the input double/int registers; the script answers
on ``output_int_register_0``: 1 = ready for a command, 2 = done with it. Real-time
commands (servoj, speedj, ...) are taken every cycle and answer ready at once;
the others run once per id and answer done, and the client then writes NO_CMD (0)
to make the script ready again. ``output_int_register_2`` carries the progress of
asynchronous moves. Command ids are ur_rtde's ``RobotCommand::Type``.
"""

import time
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Callable

from sim_fakes.ur5.motion import MotionFault, UR5Motion

READY, DONE = 1, 2
WATCHDOG_STOP_DECEL = 10.0  # rad/s^2: a tripped watchdog stops the program, the arm brakes hard


class Cmd(IntEnum):
    NO_CMD = 0
    MOVEJ = 1
    MOVEL = 3
    SPEEDJ = 9
    SPEEDL = 10
    SERVOJ = 11
    SPEED_STOP = 15
    SERVO_STOP = 16
    SERVOL = 24
    PROTECTIVE_STOP = 31
    STOPL = 33
    STOPJ = 34
    SET_WATCHDOG = 35
    STOP_SCRIPT = 255


# The script's own list of commands it processes every cycle without a done/clear round.
REALTIME = frozenset({24, 11, 9, 10, 6, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})


@dataclass
class Registers:
    """General purpose RTDE registers, both directions (48 int, 48 double, bits as ints)."""

    in_int: list = field(default_factory=lambda: [0] * 48)
    in_double: list = field(default_factory=lambda: [0.0] * 48)
    out_int: list = field(default_factory=lambda: [0] * 48)
    out_double: list = field(default_factory=lambda: [0.0] * 48)
    in_bits: int = 0
    out_bits: int = 0


class ControlScript:
    """The emulated program. ``on_fault(reason)``: the controller must protective-stop;
    ``on_end(reason)``: the program ended (stop script, watchdog)."""

    def __init__(self, regs: Registers, motion: UR5Motion, on_fault: Callable[[str], None],
                 on_end: Callable[[str], None], offset: int = 0):
        self.regs, self.motion, self.offset = regs, motion, offset
        self.on_fault, self.on_end = on_fault, on_end
        self.executing = False
        self._waiting_for_rest = False
        self._async_running = False
        self._async_ops = self._async_writes = 0
        self.watchdog_hz = 0.0
        self.last_input_ns = time.monotonic_ns()
        self.watchdog_trips = 0
        self.commands_seen: dict[int, int] = {}
        self.out_int(0, READY)  # signal_ready() before the main loop
        self._async_progress(None)

    # -- registers with the script's offset -------------------------------------------
    def in_int(self, i: int) -> int:
        return self.regs.in_int[i + self.offset]

    def in_double(self, i: int) -> float:
        return self.regs.in_double[i + self.offset]

    def out_int(self, i: int, value: int) -> None:
        self.regs.out_int[i + self.offset] = int(value)

    def kick(self, now_ns: int) -> None:
        """An input package carrying the command register arrived (feeds the watchdog)."""
        self.last_input_ns = now_ns

    # -- the main loop, once per controller period ------------------------------------------
    def tick(self, now_ns: int) -> None:
        if self.watchdog_hz > 0 and now_ns - self.last_input_ns > 1e9 / self.watchdog_hz:
            self.watchdog_trips += 1
            self.motion.stop(WATCHDOG_STOP_DECEL)
            self.on_end(f"RTDE watchdog: no input for more than {1000 / self.watchdog_hz:.0f} ms")
            return
        cmd = self.in_int(0)
        try:
            if cmd in REALTIME:
                self._count(cmd)
                self._realtime(cmd)
                self.out_int(0, READY)
            elif cmd == Cmd.NO_CMD:
                self.executing = False
                if not self._waiting_for_rest:
                    self.out_int(0, READY)
            elif not self.executing:
                self.executing = True
                self._count(cmd)
                self._command(cmd)
        except MotionFault as e:
            self.on_fault(str(e))

    def after_motion(self) -> None:
        """Finish waiting commands and async moves once the arm is at rest."""
        if self.motion.moving:
            return
        if self._waiting_for_rest:
            self._waiting_for_rest = False
            self.out_int(0, DONE)
        if self._async_running:
            self._async_running = False
            self._async_progress(None)

    # -- commands -----------------------------------------------------------------------
    def _realtime(self, cmd: int) -> None:
        d = self.in_double
        if cmd == Cmd.SERVOJ:
            self.motion.servoj([d(i) for i in range(6)], lookahead_time=d(9))
        elif cmd == Cmd.SPEEDJ:
            self.motion.speedj([d(i) for i in range(6)], a=d(6))
        # other real-time commands (force mode, servoL, ...) are accepted and ignored

    def _command(self, cmd: int) -> None:
        d = self.in_double
        if cmd in (Cmd.MOVEJ, Cmd.MOVEL):
            target = [d(i) for i in range(6)]
            if cmd == Cmd.MOVEJ:
                self.motion.movej(target, v=d(6), a=d(7))
            else:
                self.motion.movel(target, v=d(6), a=d(7))
            self._finish(asynchronous=bool(self.in_int(1)))
        elif cmd in (Cmd.STOPJ, Cmd.STOPL):
            self._async_running = False
            self.motion.stop(d(0))
            self._finish(asynchronous=bool(self.in_int(1)))
        elif cmd in (Cmd.SERVO_STOP, Cmd.SPEED_STOP):
            self.motion.stop(d(0))
            self._finish(asynchronous=False)
        elif cmd == Cmd.SET_WATCHDOG:
            self.watchdog_hz, self.last_input_ns = max(0.0, d(0)), time.monotonic_ns()
            self.out_int(0, DONE)
        elif cmd == Cmd.PROTECTIVE_STOP:
            self.on_fault("protective_stop() called by the control script")
        elif cmd == Cmd.STOP_SCRIPT:
            self.on_end("stop script received")
        else:  # not emulated: acknowledge so that the client does not wait for minutes
            self.out_int(0, DONE)

    def _finish(self, *, asynchronous: bool) -> None:
        if asynchronous:
            self._async_running = True
            self._async_progress(0)
            self.out_int(0, DONE)
        else:
            self._waiting_for_rest = True

    def _async_progress(self, progress: int | None) -> None:
        """output_int_register_2: op id (bits 24-30), write count (16-22), running (15), progress."""
        self._async_writes = (self._async_writes + 1) % 128
        if progress == 0:
            self._async_ops = (self._async_ops + 1) % 128
        value = (self._async_ops << 24) | (self._async_writes << 16)
        if progress is not None:
            value |= 0x8000 | (progress & 0x7FFF)
        self.out_int(2, value)

    def _count(self, cmd: int) -> None:
        self.commands_seen[cmd] = self.commands_seen.get(cmd, 0) + 1
