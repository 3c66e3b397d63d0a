"""The envelope's continuous motions: checked servo streams and guarded moves.

``SafeServoStream`` wraps an arm's own servo stream (the UR5's servoJ stream): every
setpoint is checked (joints, per-step speed against the previous setpoint, tool points
in the box, the body against floor, obstacles and itself) before it is sent; the first
violating setpoint is not sent, the stream is stopped straight at the controller
(``stop()``: servoStop on the UR5) and ``LimitViolation`` is raised. The check's cost is
kept per stream (``check_cost``) for the loop benchmark.

``guarded_move`` checks the whole straight line up front (every 1 mm waypoint: tool points
in the box, body clear), the speed, the travel and the force cap; while it runs, a
predicate that raises (a tactile stream gone stale) or a measured force over the cap stops
the arm in the same cycle, before the next setpoint. The arm's own force reading (the UR's
TCP force estimate) guards what no taxel feels: risen ``force_guard_n`` over its reading
at the move's start, it ends the move like a contact, with ``reason`` "force"
(``ForceGuard``). It runs on the arm's own guarded move (the UR5 driver's, which follows
the same planned line) or, for arms without one, as a checked servo stream along the line
(``pace(step)`` sets the rate; none for simulated arms). ``guarded_line``: a straight move
guarded on the force alone (declutter's descents and sweeps, the way down to a touch).
"""

import time
from dataclasses import dataclass

import numpy as np

from core.errors import LimitViolation, PlanningError
from core.transforms import rotation_angle
from drivers.interfaces import JointState
from drivers.ur5 import GuardedMoveResult, ServoStep, plan_line

GUARDED_STEP_M = 0.001  # waypoint spacing of a guarded line (the UR5 driver plans the same)
# The baseline is the mean of this many readings at the move's start (its noise averaged down,
# so one reading over the guard may end the move: a flat finger face on a stiff object adds
# ~25 N per 0.2 mm cycle, and waiting a second cycle would meet the 50 N stop first).
BASELINE_READINGS = 10


class ForceGuard:
    """Watches the arm's external force reading (N, base frame) during one guarded move.

    The baseline (the estimate's offset, a payload error) is the running mean of the first
    BASELINE_READINGS readings that did not rise over the guard; ``tripped`` once a reading
    rises over ``limit_n`` from it."""

    def __init__(self, read, limit_n: float):
        self.read, self.limit_n = read, float(limit_n)
        self.readings: list[np.ndarray] = []
        self.tripped, self.peak_n = False, 0.0

    def __call__(self, state=None) -> bool:
        """One cycle. ``state``: the cycle's arm state; its ``tcp_force`` (the UR5 driver's, read in
        the same RTDE sample) saves a second read per cycle, else ``read()`` is asked."""
        force = getattr(state, "tcp_force", None)
        force = self.read() if force is None else force
        if force is None:
            return False
        force = np.asarray(force, float)
        rise = float(np.linalg.norm(force - np.mean(self.readings, axis=0))) if self.readings else 0.0
        if len(self.readings) < BASELINE_READINGS and rise <= self.limit_n:
            self.readings.append(force)  # a contact right at the start is not averaged into the baseline
        self.peak_n = max(self.peak_n, rise)
        self.tripped = self.tripped or rise > self.limit_n
        return self.tripped


@dataclass
class CheckCost:
    """What the setpoint checks cost: count, total and worst (ms)."""

    checks: int = 0
    total_ms: float = 0.0
    max_ms: float = 0.0

    def add(self, ns: int) -> None:
        ms = ns / 1e6
        self.checks += 1
        self.total_ms += ms
        self.max_ms = max(self.max_ms, ms)

    @property
    def mean_ms(self) -> float:
        return self.total_ms / self.checks if self.checks else 0.0


class SafeServoStream:
    """An arm's servo stream behind the envelope; everything but ``send``/``step`` is the stream's own."""

    def __init__(self, arm, stream):
        self._arm, self._stream = arm, stream
        self.check_cost = CheckCost()
        self.cost_samples_ns: list[int] = []

    def __getattr__(self, name):
        return getattr(self._stream, name)

    def send(self, q) -> None:
        """Check one setpoint (rad) against the last one sent, then send it; else stop and raise."""
        t0 = time.perf_counter_ns()
        try:
            q = self._arm.envelope.check_setpoint(self._stream.q_cmd, q, self._stream.dt)
        except LimitViolation:
            self._arm.stop()  # straight to the controller: the stream ends here
            raise
        finally:
            dt = time.perf_counter_ns() - t0
            self.check_cost.add(dt)
            self.cost_samples_ns.append(dt)
        self._stream.send(q)

    def step(self) -> ServoStep:
        """Read, plan one cycle, check and send it."""
        state = self._stream.read()
        q, _, _, finished = self._stream.planner.step()
        self.send(q)
        return ServoStep(state, self._stream.q_cmd, finished)


def checked_line(arm, q0, direction_base, max_travel_m: float) -> np.ndarray:
    """The guarded line's waypoints, every one inside the envelope, or LimitViolation at the first out."""
    try:
        path = plan_line(arm.model, q0, direction_base, max_travel_m, GUARDED_STEP_M)
    except PlanningError as exc:
        raise LimitViolation(f"{arm.name}: guarded move refused: {exc}", quantity="guarded_line",
                             value=max_travel_m, limit="reachable line") from exc
    for k, q in enumerate(path[1:], 1):
        arm.envelope.check_configuration(q, f"guarded move at {min(k * GUARDED_STEP_M, max_travel_m) * 1e3:.0f} mm "
                                            f"of {max_travel_m * 1e3:.0f} mm")
    return path


def guarded_move(arm, direction_base, predicate, *, speed_m_s: float, max_travel_m: float,
                 max_force_n: float | None = None, contact_force=None, pace=None) -> GuardedMoveResult:
    """See the module docstring. ``contact_force()`` (N), when given, is read every cycle after the
    predicate and checked against ``max_force_n`` (default: the arm's cap)."""
    cap = arm.limits.max_contact_force_n if max_force_n is None else max_force_n
    arm.check_touch(speed_m_s=speed_m_s, max_force_n=cap if cap is not None else 0.0, max_travel_m=max_travel_m)
    q0 = arm.arm.joint_state().q
    path = checked_line(arm, q0, direction_base, max_travel_m)
    limit = arm.limits.force_guard_n
    force_guard = ForceGuard(arm.arm.external_force, limit) if limit is not None else None

    def guard(state):
        try:
            hit = predicate(state)
            if contact_force is not None:
                arm.check_contact_force(float(contact_force()), cap)
            if not hit and force_guard is not None and force_guard(state):
                return True
            return hit
        except BaseException:
            arm.stop()  # before the next setpoint: straight to the controller
            raise

    inner = getattr(arm.arm, "guarded_move", None)
    if inner is not None:
        result = inner(direction_base, guard, speed_m_s=speed_m_s, max_travel_m=max_travel_m, pace=pace)
    else:
        result = _servo_line(arm, path, guard, speed_m_s, max_travel_m, pace)
    if force_guard is not None and force_guard.tripped:
        result.reason = "force"
    return result


def _servo_line(arm, path: np.ndarray, guard, speed_m_s: float, max_travel_m: float, pace) -> GuardedMoveResult:
    """Step the checked line at ``speed_m_s`` with ``arm.servo_joints`` until ``guard`` fires."""
    step_m = speed_m_s * arm.limits.servo_dt_s
    result = GuardedMoveResult(False, "max_travel", 0.0, 0)

    def q_at(s: float) -> np.ndarray:
        x = min(max(s / GUARDED_STEP_M, 0.0), len(path) - 1.0)
        k = min(int(x), len(path) - 2)
        return path[k] + (x - k) * (path[k + 1] - path[k])

    def step() -> bool:
        result.cycles += 1
        state: JointState = arm.arm.joint_state()
        hit = guard(state)
        if hit:
            q = np.array(getattr(hit, "q", state.q), float)
            result.contacted, result.reason = True, "contact"
            result.contact_cycle = result.stop_cycle = result.cycles
            result.t_ns_stop, result.t_ns_at_contact = state.t_ns, getattr(hit, "t_ns", state.t_ns)
            result.q_at_contact, result.T_base_tool_at_contact = q, arm.model.fk(q)
            return False
        if result.travel_m >= max_travel_m - 1e-12:
            return False
        result.travel_m = min(result.travel_m + step_m, max_travel_m)
        arm.servo_joints(q_at(result.travel_m))
        return True

    try:
        if pace is None:
            while step():
                pass
        else:
            pace(step)
    finally:
        arm.stop()
    return result


def guarded_line(arm, T_base_tool_to: np.ndarray, *, speed_m_s: float, timeout_s: float = 30.0) -> float | None:
    """A straight move of the tool from where the arm stands to ``T_base_tool_to`` (tool0, base
    frame), guarded on the arm's force reading alone, in pieces of at most ``max_guarded_travel_m``:
    None when it arrived, else the travel (m) at which the force guard stopped it. Without a force
    reading, or when the move turns the tool (a guarded line holds its orientation), it is a plain
    linear ``move_pose`` at ``speed_m_s``."""
    T0, T1 = arm.model.fk(arm.arm.joint_state().q), np.asarray(T_base_tool_to, float)
    delta = T1[:3, 3] - T0[:3, 3]
    length = float(np.linalg.norm(delta))
    lim = arm.limits
    turn = rotation_angle(T0[:3, :3].T @ T1[:3, :3])
    if length < 1e-4 or turn > 1e-3 or lim.force_guard_n is None or arm.arm.external_force() is None:
        arm.move_pose(T1, linear=True, speed_scale=min(1.0, speed_m_s / lim.max_tcp_speed_m_s), timeout_s=timeout_s)
        return None
    pieces = int(np.ceil(length / (lim.max_guarded_travel_m or length) - 1e-9))
    for k in range(pieces):
        result = arm.guarded_move(delta / length, lambda state: False, speed_m_s=speed_m_s,
                                  max_travel_m=length / pieces)
        if result.reason == "force":
            return k * length / pieces + result.travel_m
    return None
