"""servoJ streaming fed by Ruckig: one ``step()`` per control cycle, in the caller's loop.

Every cycle reads the state (link, safety and script checked), steps the online
planner and sends one ``servoJ``. That input package is also what feeds the RTDE
watchdog armed by ``start()``: the script polls ``input_int_register_0`` once per
controller cycle, so a separate ``kickWatchdog()`` (which writes NO_CMD there) in the
same cycle would hide the servoJ from it. ``kick()`` is for cycles that send nothing.

``servoJ`` takes positional arguments only; speed and acceleration are unused by UR.
Not thread-safe: one control thread owns the stream (and the ur_rtde interfaces).
"""

from dataclasses import dataclass

import numpy as np

from core.errors import SafetyStop
from drivers.ur5.link import Link, URState
from planning.trajectories import MotionLimits, OnlineJointPlanner

STEP_SLACK = 1.05  # a streamed step may exceed dq_max * dt by 5 % (discrete setpoints)
SETTLED_SPEED = 1e-3  # rad/s on every joint: the arm is at rest
SETTLED_ERROR = 1e-4  # rad between command and arm


@dataclass(frozen=True)
class ServoStep:
    """What one cycle read and sent: the state before the command, the command (rad)."""

    state: URState
    q_cmd: np.ndarray
    finished: bool


class ServoStream:
    """A streaming session; ``start()`` it, then ``step()`` (or ``read()`` + ``send()``) per cycle."""

    def __init__(self, link: Link, limits: MotionLimits, *, dt: float, lookahead_s: float, gain: float,
                 watchdog_hz: float, stop_deceleration: float):
        self.link, self.limits, self.dt = link, limits, dt
        self.lookahead_s, self.gain = lookahead_s, gain
        self.watchdog_hz, self.stop_deceleration = watchdog_hz, stop_deceleration
        self.planner: OnlineJointPlanner | None = None
        self.q_cmd: np.ndarray | None = None
        self.active = False
        self.cycles = 0

    def start(self, state: URState) -> None:
        """Begin at the measured ``state`` (fresh, checked by the caller); arm the watchdog."""
        self.planner = OnlineJointPlanner(self.limits, state.q, dt=self.dt)
        self.q_cmd = state.q.copy()
        if not self.link.call(self.link.ctrl.setWatchdog, self.watchdog_hz):
            self._explain("setWatchdog()")
        self.active = True

    # -- per cycle -----------------------------------------------------------------------------
    def read(self) -> URState:
        """This cycle's state; ends the stream with the error when the arm may not move."""
        state = self.link.read()
        try:
            self.link.check_motion_allowed(state)
        except Exception:
            self.active = False
            raise
        return state

    def send(self, q) -> None:
        """One servoJ to ``q`` (rad); refused when the step beats the velocity limits."""
        if not self.active:  # stopped (stop() from any thread, a fault): nothing more goes out
            raise SafetyStop("servo stream was stopped (stop() or a fault); start a new stream to move again")
        q = np.asarray(q, float)
        step = np.abs(q - self.q_cmd)
        allowed = self.limits.velocity * self.dt * STEP_SLACK
        if np.any(step > allowed):
            j = int(np.argmax(step / allowed))
            self.active = False
            raise SafetyStop(f"servo step on {self.limits.joint(j)} is {step[j]:.5f} rad in {self.dt} s, over "
                             f"its velocity limit ({allowed[j]:.5f} rad per cycle); stream refused")
        try:
            ok = self.link.call(self.link.ctrl.servoJ, q.tolist(), 0.0, 0.0, self.dt, self.lookahead_s, self.gain)
        except Exception:
            self.active = False
            raise
        if not ok:
            self._explain("servoJ()")
        self.q_cmd = q.copy()
        self.cycles += 1

    def kick(self) -> None:
        """Feed the watchdog in a cycle that sends no servoJ."""
        self.link.call(self.link.ctrl.kickWatchdog)

    def step(self) -> ServoStep:
        """Read, plan one cycle, send it."""
        state = self.read()
        q, _, _, finished = self.planner.step()
        self.send(q)
        return ServoStep(state, self.q_cmd, finished)

    # -- targets -----------------------------------------------------------------------------
    def set_target(self, q) -> None:
        """A new joint target (rad) for Ruckig; the next step replans."""
        self.planner.set_target(q)

    def resync(self) -> None:
        """Restart the planner from the last command, at rest (after commands sent around it)."""
        self.planner.reset(self.q_cmd)

    def hold(self) -> None:
        """Brake to rest as fast as the limits allow."""
        self.planner.stop()

    # -- ending --------------------------------------------------------------------------------
    def settled(self, state: URState) -> bool:
        return bool(np.all(np.abs(state.dq) < SETTLED_SPEED) and np.all(np.abs(state.q - self.q_cmd) < SETTLED_ERROR))

    def finish(self, settle_timeout_s: float = 1.0) -> URState:
        """Keep sending the last command until the arm is at rest, then servoStop.

        Holding first keeps the watchdog fed and lets servoj's lag run out, so that
        servoStop (which waits for rest) returns within a cycle.
        """
        ctrl = self.link.ctrl
        state = self.read()
        for _ in range(max(1, int(settle_timeout_s / self.dt))):
            if self.settled(state):
                break
            t0 = ctrl.initPeriod()
            self.send(self.q_cmd)
            ctrl.waitPeriod(t0)
            state = self.read()
        self.active = False
        if not self.link.call(ctrl.servoStop, self.stop_deceleration):
            self._explain("servoStop()")
        return state

    def _explain(self, call: str) -> None:
        self.active = False
        self.link.explain_refusal(call)
