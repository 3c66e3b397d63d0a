"""A guarded move: advance tool0 along a straight line until a predicate fires, stop
within one control cycle, report the pose at the contact sample.

The line is planned once (``cartesian_line``: joint waypoints every ``path_step_m``,
orientation held); Ruckig shapes the speed along it (1-DoF online profile, so a
stop is never a jump); each cycle the arc length is turned into joints by linear
interpolation between waypoints (a 1 mm chord leaves the line by micrometres).

Per cycle, in order: read the state (link, safety, script checked), ask the predicate,
then send. When the predicate fires the setpoint sent in that same cycle is the hold
(the measured joints, or the last command when going back there would be a step over
the velocity limit), so ``stop_cycles`` is 0 unless the caller's loop missed a cycle.
The pose at contact is FK of the joints the contact was measured at: the predicate may
return a ``ContactSample`` naming them (a sensor sample older than this cycle's state).
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from core.errors import PlanningError, SafetyStop
from drivers.ur5.link import URState
from drivers.ur5.stream import ServoStream
from planning.kinematics import RobotModel
from planning.trajectories import MotionLimits, OnlineJointPlanner, cartesian_line

SETTLE_S = 0.5  # after the stop, hold at most this long for the arm to come to rest


@dataclass(frozen=True)
class ContactSample:
    """Where a contact was measured: monotonic time (ns) and the joints then (rad)."""

    t_ns: int
    q: np.ndarray


Predicate = Callable[[URState], "bool | ContactSample"]


@dataclass
class GuardedMoveResult:
    """Outcome. Poses: tool0 in the arm's base frame (m); ``travel_m`` along the line."""

    contacted: bool
    reason: str  # "contact" or "max_travel"
    travel_m: float
    cycles: int
    contact_cycle: int | None = None
    stop_cycle: int | None = None
    t_ns_stop: int | None = None  # monotonic time of the state read in the stop cycle
    t_ns_at_contact: int | None = None
    q_at_contact: np.ndarray | None = None
    T_base_tool_at_contact: np.ndarray | None = None

    @property
    def stop_cycles(self) -> int | None:
        """Cycles from the one that saw the contact to the one whose setpoint stopped advancing
        (None without a contact: a move that ran its whole travel stopped for no contact)."""
        if self.stop_cycle is None or self.contact_cycle is None:
            return None
        return self.stop_cycle - self.contact_cycle


def plan_line(model: RobotModel, q_start, direction_base, max_travel_m: float,
              path_step_m: float = 0.001) -> np.ndarray:
    """Joint waypoints (rad) moving tool0 ``max_travel_m`` along ``direction_base`` from ``q_start``."""
    u = np.asarray(direction_base, float)
    norm = float(np.linalg.norm(u))
    if not norm > 0:
        raise PlanningError(f"guarded move: direction {u.tolist()} has no length")
    return np.array(cartesian_line(model, q_start, None, u / norm, max_travel_m, path_step_m))


class GuardedMove:
    """Per-cycle state machine; ``step()`` returns False once the arm is held at rest."""

    def __init__(self, stream: ServoStream, model: RobotModel, start: URState, direction_base, predicate: Predicate,
                 *, speed_m_s: float, max_travel_m: float, accel_m_s2: float, path_step_m: float = 0.001,
                 path: np.ndarray | None = None):
        """``path``: the waypoints of ``plan_line`` for this start, when planned beforehand
        (planning costs tens of ms: keep it out of a running loop)."""
        self.stream, self.model, self.predicate = stream, model, predicate
        if path is None:
            path = plan_line(model, start.q, direction_base, max_travel_m, path_step_m)
        elif np.max(np.abs(path[0] - start.q)) > 1e-3:
            raise PlanningError("guarded move: the given path does not start at the arm's joints; plan it again")
        self.path = np.asarray(path, float)
        self.path_step, self.max_travel = path_step_m, max_travel_m
        limits = MotionLimits([speed_m_s], [accel_m_s2], [20.0 * accel_m_s2])  # full ramp in ~50 ms
        self.profile = OnlineJointPlanner(limits, [0.0], dt=stream.dt)
        self.profile.set_target([max_travel_m])
        self.phase, self.cycle, self.hold_q = "advancing", 0, None
        self.result = GuardedMoveResult(False, "max_travel", 0.0, 0)

    def _q_at(self, s: float) -> np.ndarray:
        x = min(max(s / self.path_step, 0.0), len(self.path) - 1.0)
        k = min(int(x), len(self.path) - 2)
        return self.path[k] + (x - k) * (self.path[k + 1] - self.path[k])

    def step(self) -> bool:
        self.cycle += 1
        self.result.cycles = self.cycle
        state = self.stream.read()
        if self.phase == "advancing":
            hit = self.predicate(state)
            if hit:
                self._contact(state, hit)
            else:
                s, _, _, finished = self.profile.step()
                self.result.travel_m = float(s[0])
                self.stream.send(self._q_at(self.result.travel_m))
                if finished:
                    self.phase, self.hold_q = "settling", self.stream.q_cmd.copy()
                    self.result.stop_cycle, self.result.t_ns_stop = self.cycle, state.t_ns
                return True
        if self.phase == "settling":
            if self.stream.settled(state) or (self.cycle - self.result.stop_cycle) * self.stream.dt > SETTLE_S:
                self.phase = "done"
                self.stream.kick()
                return False
        self.stream.send(self.hold_q)
        return True

    def _contact(self, state: URState, hit) -> None:
        q = np.array(hit.q, float) if isinstance(hit, ContactSample) else state.q.copy()
        t_ns = hit.t_ns if isinstance(hit, ContactSample) else state.t_ns
        r = self.result
        r.contacted, r.reason = True, "contact"
        r.contact_cycle = r.stop_cycle = self.cycle
        r.t_ns_stop = state.t_ns
        r.t_ns_at_contact, r.q_at_contact = t_ns, q
        r.T_base_tool_at_contact = self.model.fk(q)
        allowed = self.stream.limits.velocity * self.stream.dt
        back = state.q if np.all(np.abs(state.q - self.stream.q_cmd) <= allowed) else self.stream.q_cmd
        self.hold_q = np.array(back, float)
        self.phase = "settling"


def run_guarded_move(stream: ServoStream, move: GuardedMove, pace=None) -> GuardedMoveResult:
    """Drive ``move`` to its end, paced by ``pace(step)`` (default: ur_rtde's initPeriod/waitPeriod).

    ``pace`` calls ``step()`` once per period until it returns False (controller.rt's
    loop fits). The stream is finished (servoStop) when the link allows it.
    """
    if pace is None:
        pace = _ur_rtde_pace(stream)
    try:
        pace(move.step)
    except SafetyStop:
        stream.active = False
        raise
    finally:
        if stream.active:
            stream.finish()
    return move.result


def _ur_rtde_pace(stream: ServoStream):
    ctrl = stream.link.ctrl

    def pace(step) -> None:
        while True:
            t0 = ctrl.initPeriod()
            if not step():
                return
            ctrl.waitPeriod(t0)
    return pace
