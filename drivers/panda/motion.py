"""The bridge's joint motion generator: one setpoint per control cycle, for either backend.

The simulated Panda steps it at 500 Hz; the libfranka backend steps it inside its
1 kHz joint-position control loop. It holds the commanded setpoint (q, dq) and one of:
- ``trajectory``: a time-optimal Ruckig trajectory (move_joints, move_pose),
- ``path``: a moving target swept along joint waypoints (linear move_pose), followed
  by Ruckig online,
- ``servo``: streamed setpoints followed by Ruckig online; a stream that pauses for
  longer than ``servo_timeout_s`` is braked to rest,
- ``stopping``: braking to rest as fast as the limits allow, then ``idle``,
- ``halted``: the robot faulted (reflex, user stop); nothing moves until ``release``.

Thread model: command threads start and stop motions, the control loop calls ``tick``;
one lock guards the state, and each command waits on its ``MotionTicket``.
"""

import threading
import time

import numpy as np

from core.errors import DeviceTimeout, PlanningError, SafetyStop
from drivers.panda.keys import MOTION_CODES
from planning.trajectories import MotionLimits, OnlineJointPlanner, plan_joint_trajectory

_PHASE_OF_MODE = {"idle": "idle", "trajectory": "moving", "path": "moving", "servo": "servo",
                  "stopping": "stopping", "halted": "halted"}


class Busy(RuntimeError):
    """A motion is already running; stop it first."""


class MotionTicket:
    """The outcome of one command, filled in by the control loop.

    ``outcome``: ``done`` | ``stopped`` | ``timeout`` | ``fault``; ``message`` says why.
    ``deadline`` (monotonic s): the loop stops the motion when it runs past it.
    """

    def __init__(self, kind: str, duration_s: float = 0.0, deadline: float | None = None):
        self.kind, self.duration_s, self.deadline = kind, duration_s, deadline
        self.outcome: str | None = None
        self.message = ""
        self._done = threading.Event()

    def finish(self, outcome: str, message: str = "") -> None:
        if not self._done.is_set():
            self.outcome, self.message = outcome, message
            self._done.set()

    def wait(self, timeout_s: float) -> bool:
        return self._done.wait(timeout_s)

    @property
    def done(self) -> bool:
        return self._done.is_set()


class JointMotionGenerator:
    """Setpoints for 7 joints within ``limits`` (the robot's hardware limits), every ``dt`` s."""

    def __init__(self, limits: MotionLimits, q0, *, dt: float, servo_timeout_s: float = 0.1, clock=time.monotonic):
        self.limits, self.dt, self.servo_timeout_s, self._clock = limits, dt, servo_timeout_s, clock
        self._lock = threading.Lock()
        self._q, self._dq = np.array(q0, float), np.zeros(limits.n_dof)
        self._mode = "idle"
        self._traj, self._t = None, 0.0
        self._planner: OnlineJointPlanner | None = None
        self._path: tuple[np.ndarray, float, float] | None = None  # waypoints, duration, progress s
        self._ticket: MotionTicket | None = None  # the running command's
        self._stop_tickets: list[MotionTicket] = []
        self._stop_outcome = ("stopped", "")
        self._last_servo = 0.0

    # -- queries ------------------------------------------------------------------------
    @property
    def phase(self) -> str:
        return _PHASE_OF_MODE[self._mode]

    @property
    def phase_code(self) -> int:
        return MOTION_CODES[self.phase]

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, int]:
        """(q, dq, phase code) of one instant: a state built from it is self-consistent."""
        with self._lock:
            return self._q.copy(), self._dq.copy(), MOTION_CODES[_PHASE_OF_MODE[self._mode]]

    def setpoint(self) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            return self._q.copy(), self._dq.copy()

    # -- commands (any thread) -----------------------------------------------------------
    def start_move(self, q_target, speed_scale: float, timeout_s: float) -> MotionTicket:
        """Plan and start a point-to-point move; SafetyStop/PlanningError when refused."""
        with self._lock:
            self._require_mode("idle")
            limits = self.limits.scaled(speed_scale, speed_scale)
            traj = plan_joint_trajectory(self._q, q_target, limits)
            _check_duration("move", traj.duration, timeout_s)
            self._traj, self._t = traj, 0.0
            self._ticket = MotionTicket("move", self._traj.duration, self._clock() + timeout_s)
            self._mode = "trajectory"
            return self._ticket

    def start_path(self, waypoints: np.ndarray, duration_s: float, speed_scale: float,
                   timeout_s: float) -> MotionTicket:
        """Sweep a target through ``waypoints`` (N, 7) in ``duration_s`` and follow it."""
        with self._lock:
            self._require_mode("idle")
            _check_duration("linear move", duration_s, timeout_s)
            self._planner = OnlineJointPlanner(self.limits.scaled(speed_scale, speed_scale), self._q, None, self.dt)
            self._path = (np.asarray(waypoints, float), max(duration_s, self.dt), 0.0)
            self._ticket = MotionTicket("path", duration_s, self._clock() + timeout_s)
            self._mode = "path"
            return self._ticket

    def servo(self, q) -> None:
        """Follow a streamed setpoint; starts servo mode from idle. SafetyStop outside limits."""
        with self._lock:
            if self._mode == "idle":
                self._planner = OnlineJointPlanner(self.limits, self._q, None, self.dt)
                self._mode = "servo"
            self._require_mode("servo")
            self._planner.set_target(q)
            self._last_servo = self._clock()

    def stop(self, outcome: str = "stopped", message: str = "stopped by a stop command") -> MotionTicket:
        """Brake to rest; the returned ticket is done at standstill. The interrupted
        command's ticket ends with ``outcome`` and ``message``."""
        ticket = MotionTicket("stop")
        with self._lock:
            if self._mode in ("idle", "halted"):
                ticket.finish("done")
                return ticket
            self._stop_tickets.append(ticket)
            self._begin_stop(outcome, message)
        return ticket

    def halt(self, message: str, q_measured=None) -> None:
        """The robot faulted: drop every motion, hold the measured position."""
        with self._lock:
            if self._ticket is not None:
                self._ticket.finish("fault", message)
            self._finish_stops()
            self._ticket, self._planner, self._traj, self._path = None, None, None, None
            if q_measured is not None:
                self._q = np.array(q_measured, float)
            self._dq[:] = 0.0
            self._mode = "halted"

    def track(self, q_measured) -> None:
        """While idle, hold the measured position (a real arm drifts within its tolerance)."""
        with self._lock:
            if self._mode == "idle":
                self._q = np.array(q_measured, float)

    def release(self, q_measured) -> None:
        """After recovery: idle at the measured position."""
        with self._lock:
            self._q, self._dq[:] = np.array(q_measured, float), 0.0
            if self._mode == "halted":
                self._mode = "idle"

    # -- control loop ---------------------------------------------------------------------
    def tick(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``dt`` s; the new setpoint (q, dq) (copies)."""
        with self._lock:
            now = self._clock()
            if self._ticket is not None and self._ticket.deadline is not None and now > self._ticket.deadline \
                    and self._mode in ("trajectory", "path"):
                self._begin_stop("timeout", f"the {self._ticket.kind} ran past its timeout; the arm was stopped")
            if self._mode == "servo" and now - self._last_servo > self.servo_timeout_s:
                self._begin_stop("stopped", "servo stream paused")
            try:
                getattr(self, f"_tick_{self._mode}")(dt)
            except (SafetyStop, PlanningError) as exc:  # Ruckig refused a step: never keep moving on it
                if self._mode == "stopping":  # last resort: hold where we are
                    self._end(*self._stop_outcome)
                    self._finish_stops()
                else:
                    self._begin_stop("fault", f"motion generator refused a step: {exc}")
            return self._q.copy(), self._dq.copy()

    def _tick_idle(self, dt: float) -> None:
        self._dq[:] = 0.0

    _tick_halted = _tick_idle

    def _tick_trajectory(self, dt: float) -> None:
        self._t += dt
        q, dq, _ = self._traj.sample(self._t)
        self._q, self._dq = q, dq
        if self._t >= self._traj.duration:
            self._end("done")

    def _tick_path(self, dt: float) -> None:
        waypoints, duration, s = self._path
        s = min(1.0, s + dt / duration)
        self._path = (waypoints, duration, s)
        x = s * (len(waypoints) - 1)
        i = min(int(x), len(waypoints) - 2)
        self._planner.set_target(waypoints[i] + (x - i) * (waypoints[i + 1] - waypoints[i]))
        if self._step_planner(dt) and s >= 1.0:
            self._end("done")

    def _tick_servo(self, dt: float) -> None:
        self._step_planner(dt)

    def _tick_stopping(self, dt: float) -> None:
        if self._step_planner(dt):
            outcome, message = self._stop_outcome
            self._end(outcome, message)
            self._finish_stops()

    # -- helpers --------------------------------------------------------------------------
    def _step_planner(self, dt: float) -> bool:
        finished = False
        for _ in range(max(1, round(dt / self.dt))):
            q, dq, _, finished = self._planner.step()
        self._q, self._dq = q.copy(), dq.copy()
        return finished

    def _begin_stop(self, outcome: str, message: str) -> None:
        if self._mode == "stopping":
            return
        self._stop_outcome = (outcome, message)
        if not np.any(np.abs(self._dq) > 1e-9):
            # Already at rest: nothing to brake (and Ruckig misreports a zero-length brake's extrema).
            self._end(outcome, message)
            self._finish_stops()
            return
        self._planner = OnlineJointPlanner(self.limits, self._q, np.clip(self._dq, -self.limits.velocity,
                                                                         self.limits.velocity), self.dt)
        self._planner.stop()
        self._mode = "stopping"

    def _end(self, outcome: str, message: str = "") -> None:
        if self._ticket is not None:
            self._ticket.finish(outcome, message)
        self._ticket, self._traj, self._path, self._planner = None, None, None, None
        self._dq[:] = 0.0
        self._mode = "idle"

    def _finish_stops(self) -> None:
        for t in self._stop_tickets:
            t.finish("done")
        self._stop_tickets.clear()

    def _require_mode(self, mode: str) -> None:
        if self._mode != mode:
            raise Busy(f"the Panda bridge is {self.phase} ({self._mode}); stop the current motion first")


def _check_duration(kind: str, duration_s: float, timeout_s: float) -> None:
    if duration_s > timeout_s:
        raise DeviceTimeout(f"the {kind} takes {duration_s:.2f} s, over timeout_s={timeout_s:.2f} s; "
                            "raise the timeout or the speed scale")
