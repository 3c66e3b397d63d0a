"""Joint trajectories with Ruckig, and straight Cartesian lines for touches.

- ``plan_joint_trajectory``: offline, time-optimal, jerk-limited point-to-point motion,
  sampled for streaming at ``STREAM_DT`` (500 Hz).
- ``OnlineJointPlanner``: Ruckig's online mode, one ``step()`` per control cycle, with a
  target that may change at any cycle (streamed motion, servoJ feeding).
- ``cartesian_line``: joint waypoints moving the TCP along a straight line (approach and
  retract of a touch), by IK seeded from the previous waypoint.

Units: rad, rad/s, rad/s^2, rad/s^3, s, m; poses ``T_base_tcp`` in the robot's base frame.
"""

import math
from dataclasses import dataclass

import numpy as np
import ruckig

from core.errors import PlanningError, SafetyStop
from core.transforms import rotation_angle
from planning._checks import as_positive, as_positive_vector, as_transform, as_vector
from planning.kinematics import RobotModel


def _frozen(a) -> np.ndarray:
    """A read-only float copy: limits and constants must not change under a planner."""
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


# Control period of the UR5 servo stream (e-Series RTDE runs at 500 Hz).
STREAM_DT = 0.002

# UR publishes joint speed limits (pi rad/s on the UR5) but no joint acceleration or jerk
# limits. URScript's default movej acceleration is 1.4 rad/s^2 and the controller accepts
# tens of rad/s^2 before it protective-stops, so these sit in between, on the gentle side:
# 4 rad/s^2 on the heavy base/shoulder/elbow joints (they swing the whole arm plus the
# gripper), 6 rad/s^2 on the light wrists. Jerk lets each joint reach that acceleration in
# 0.1 s (50 cycles at 500 Hz), smooth enough for servoJ's lookahead filter not to overshoot.
# The same values are the shipped config's (config/cell.yaml ur5.joint_limits).
UR5_ACCELERATION_MAX = _frozen([4.0, 4.0, 4.0, 6.0, 6.0, 6.0])
UR5_JERK_MAX = _frozen([40.0, 40.0, 40.0, 60.0, 60.0, 60.0])
# Franka's published hardware limits (REFERENCE.md); libfranka aborts a motion that
# exceeds them, so scale them down (MotionLimits.scaled) for routine motion.
PANDA_ACCELERATION_MAX = _frozen([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
PANDA_JERK_MAX = _frozen([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])
_DEFAULTS = {"ur5": (UR5_ACCELERATION_MAX, UR5_JERK_MAX),
             "panda": (PANDA_ACCELERATION_MAX, PANDA_JERK_MAX)}

# Position slack for limit checks (rad): Ruckig lands on targets to ~1e-12.
_POS_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """Per-joint kinematic limits for one robot: all (n,) and > 0.

    ``velocity`` rad/s, ``acceleration`` rad/s^2, ``jerk`` rad/s^3. Optional position
    limits ``q_min`` / ``q_max`` (rad) make planners refuse targets and overshoots
    outside them with ``SafetyStop``; ``joint_names`` only improve messages.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    q_min: np.ndarray | None = None
    q_max: np.ndarray | None = None
    joint_names: tuple[str, ...] | None = None

    def __post_init__(self):
        n = np.size(self.velocity)
        for f in ("velocity", "acceleration", "jerk"):
            object.__setattr__(self, f, _frozen(as_positive_vector(f"limits.{f}", getattr(self, f), n)))
        if (self.q_min is None) != (self.q_max is None):
            raise PlanningError("limits.q_min and limits.q_max must be given together")
        if self.q_min is not None:
            lo, hi = as_vector("limits.q_min", self.q_min, n), as_vector("limits.q_max", self.q_max, n)
            if not (lo < hi).all():
                i = int(np.flatnonzero(lo >= hi)[0])
                raise PlanningError(f"limits.q_min[{i}] = {lo[i]} is not below limits.q_max[{i}] = {hi[i]}")
            object.__setattr__(self, "q_min", _frozen(lo))
            object.__setattr__(self, "q_max", _frozen(hi))
        if self.joint_names is not None and len(self.joint_names) != n:
            raise PlanningError(f"limits.joint_names has {len(self.joint_names)} names for {n} joints")

    @property
    def n_dof(self) -> int:
        return self.velocity.size

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0, jerk: float = 1.0) -> "MotionLimits":
        """A copy with the dynamic limits multiplied by factors in (0, 1]."""
        for name, f in (("velocity", velocity), ("acceleration", acceleration), ("jerk", jerk)):
            if not 0.0 < f <= 1.0:
                raise PlanningError(f"{name} scale is {f}; it must be in (0, 1]")
        return MotionLimits(self.velocity * velocity, self.acceleration * acceleration,
                            self.jerk * jerk, self.q_min, self.q_max, self.joint_names)

    def joint(self, i: int) -> str:
        return self.joint_names[i] if self.joint_names else f"joint {i}"


def limits_for(model: RobotModel, *, acceleration=None, jerk=None) -> MotionLimits:
    """Motion limits of ``model``: its (possibly config-narrowed) velocity and position
    limits, with acceleration and jerk from the arguments or this module's defaults."""
    default_acc, default_jerk = _DEFAULTS.get(model.name, (None, None))
    acceleration = default_acc if acceleration is None else acceleration
    jerk = default_jerk if jerk is None else jerk
    if acceleration is None or jerk is None:
        raise PlanningError(f"no default acceleration/jerk limits for robot {model.name!r}; pass them")
    return MotionLimits(model.dq_max, acceleration, jerk, model.q_min, model.q_max, model.joint_names)


@dataclass(frozen=True)
class TrajectorySamples:
    """A trajectory sampled for streaming: sample k is sent at ``t[k] = k * dt`` s.

    ``q``, ``dq``, ``ddq`` (N, n) hold the state at ``min(t, duration)``, so the last
    sample is the target at rest; N = ceil(duration / dt) + 1.
    """

    dt: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


class JointTrajectory:
    """A time-optimal, jerk-limited joint trajectory; time ``t`` in s from its start."""

    def __init__(self, trajectory: ruckig.Trajectory, q_start: np.ndarray, q_end: np.ndarray):
        self._traj = trajectory
        self.duration = float(trajectory.duration)
        self.q_start, self.q_end = _frozen(q_start), _frozen(q_end)

    def __repr__(self) -> str:
        return f"JointTrajectory(duration={self.duration:.3f} s, n_dof={self.q_end.size})"

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq, ddq) at time ``t``; clamped to [0, duration] (at rest at the end)."""
        t = min(max(float(t), 0.0), self.duration)
        q, dq, ddq = self._traj.at_time(t)
        return np.array(q), np.array(dq), np.array(ddq)

    def samples(self, dt: float = STREAM_DT) -> TrajectorySamples:
        """The whole trajectory every ``dt`` s, ready for streaming at 1/dt Hz."""
        dt = as_positive("dt", dt)
        n = math.ceil(self.duration / dt - 1e-9) + 1
        t = np.arange(n) * dt
        out = np.array([np.concatenate(self._traj.at_time(min(float(ti), self.duration))) for ti in t])
        k = self.q_end.size
        return TrajectorySamples(dt, t, out[:, :k], out[:, k:2 * k], out[:, 2 * k:])


def plan_joint_trajectory(q0, q1, limits: MotionLimits, dq0=None) -> JointTrajectory:
    """Time-optimal trajectory from ``q0`` (moving at ``dq0``, default rest) to ``q1`` at rest.

    Raises ``SafetyStop`` when ``q1`` or the path (an overshoot from ``dq0``) leaves the
    position limits, ``PlanningError`` for bad input or a Ruckig failure.
    """
    n = limits.n_dof
    q0, q1 = as_vector("q0", q0, n), as_vector("q1", q1, n)
    dq0 = np.zeros(n) if dq0 is None else as_vector("dq0", dq0, n)
    _check_positions("q1", q1, limits)
    _check_speeds("dq0", dq0, limits)
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.current_velocity = q0, dq0
    inp.target_position = q1
    _set_limits(inp, limits)
    traj = ruckig.Trajectory(n)
    try:
        result = ruckig.Ruckig(n).calculate(inp, traj)
    except ruckig.RuckigError as e:
        raise PlanningError(f"trajectory planning refused its input: {e}".strip()) from e
    if result != ruckig.Result.Working:
        raise PlanningError(f"trajectory planning failed ({result}) from q0 {q0.tolist()} to q1 {q1.tolist()}")
    _check_extrema(traj, limits)
    return JointTrajectory(traj, q0, q1)


class OnlineJointPlanner:
    """Ruckig online: one ``step()`` per control cycle of ``dt`` s towards a moving target.

    ``step()`` returns ``(q, dq, ddq, finished)``; the arrays are this planner's own
    buffers, overwritten by the next step (copy them to keep them), so a 500 Hz loop
    allocates nothing beyond Ruckig's binding. ``set_target`` may be called at any cycle;
    the next step replans from the current state (about 10-50 us). Not thread-safe.
    """

    def __init__(self, limits: MotionLimits, q0, dq0=None, dt: float = STREAM_DT):
        self.limits, self.dt, n = limits, as_positive("dt", dt), limits.n_dof
        self._otg = ruckig.Ruckig(n, self.dt)
        self._inp, self._out = ruckig.InputParameter(n), ruckig.OutputParameter(n)
        _set_limits(self._inp, limits)
        self._q, self._dq, self._ddq = np.zeros(n), np.zeros(n), np.zeros(n)
        self.reset(q0, dq0)

    @property
    def target(self) -> np.ndarray:
        return np.array(self._inp.target_position)

    def reset(self, q, dq=None) -> None:
        """Restart from a measured state (at rest unless ``dq``) and hold it as the target."""
        n = self.limits.n_dof
        q = as_vector("q", q, n)
        dq = np.zeros(n) if dq is None else as_vector("dq", dq, n)
        self._inp.current_position, self._inp.current_velocity = q, dq
        self._inp.current_acceleration = np.zeros(n)
        self._q[:], self._dq[:], self._ddq[:] = q, dq, 0.0
        self.set_target(q)

    def set_target(self, q, dq=None) -> None:
        """Move to joint target ``q`` (rad), arriving with velocity ``dq`` (default rest)."""
        n = self.limits.n_dof
        q = as_vector("target q", q, n)
        dq = np.zeros(n) if dq is None else as_vector("target dq", dq, n)
        _check_positions("target q", q, self.limits)
        _check_speeds("target dq", dq, self.limits)
        self._inp.control_interface = ruckig.ControlInterface.Position
        self._inp.target_position, self._inp.target_velocity = q, dq
        self._inp.target_acceleration = np.zeros(n)

    def stop(self) -> None:
        """Brake to rest as fast as the limits allow, wherever that ends (then hold there)."""
        self._inp.control_interface = ruckig.ControlInterface.Velocity
        self._inp.target_velocity = np.zeros(self.limits.n_dof)
        self._inp.target_acceleration = np.zeros(self.limits.n_dof)

    def step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Advance one cycle: the setpoint (q, dq, ddq) for the next ``dt`` and whether it
        has reached the target (or rest, after ``stop()``)."""
        try:
            result = self._otg.update(self._inp, self._out)
        except ruckig.RuckigError as e:
            raise PlanningError(f"online trajectory step refused its input: {e}".strip()) from e
        if result != ruckig.Result.Working and result != ruckig.Result.Finished:
            raise PlanningError(f"online trajectory step failed ({result}) towards {self.target.tolist()}")
        out = self._out
        if out.new_calculation and self.limits.q_min is not None:
            _check_extrema(out.trajectory, self.limits)
        out.pass_to_input(self._inp)
        self._q[:], self._dq[:], self._ddq[:] = out.new_position, out.new_velocity, out.new_acceleration
        return self._q, self._dq, self._ddq, result == ruckig.Result.Finished


def cartesian_line(model: RobotModel, q_start, T_start, direction, distance_m: float,
                   step_m: float, *, tool_offset=None, obstacles=(),
                   max_joint_step_rad: float = 0.2) -> list[np.ndarray]:
    """Joint waypoints moving the TCP ``distance_m`` along ``direction`` with fixed orientation.

    ``T_start``: TCP pose ``T_base_tcp`` at ``q_start`` (None: computed by FK with
    ``tool_offset`` = ``T_tool_tcp``); ``direction``: unit vector in the base frame.
    Returns ``[q_start, q_1, ..., q_N]``, waypoint k at ``min(k * step_m, distance_m)``
    along the line, each by IK seeded from the one before. A retract is the same call
    from the contact pose with the opposite direction.

    Raises ``PlanningError`` naming the distance reached when IK fails (workspace edge,
    singularity), a joint jumps more than ``max_joint_step_rad`` between waypoints (a
    branch flip), or a waypoint collides with the arm itself or ``obstacles`` (boxes in
    the base frame; leave out the object the touch is meant to reach).
    """
    q_prev = as_vector("q_start", q_start, model.n_dof)
    model.check_joint_limits(q_prev)
    tool = None if tool_offset is None else as_transform("tool_offset", tool_offset)
    T_fk = model.fk(q_prev) if tool is None else model.fk(q_prev) @ tool
    T0 = T_fk if T_start is None else as_transform("T_start", T_start)
    _check_start(T0, T_fk)
    u = _unit("direction", direction)
    distance, step = as_positive("distance_m", distance_m), as_positive("step_m", step_m)
    max_jump = as_positive("max_joint_step_rad", max_joint_step_rad)
    n = math.ceil(distance / step - 1e-9)
    path = [q_prev]
    for k in range(1, n + 1):
        s = min(k * step, distance)
        T = T0.copy()
        T[:3, 3] += s * u
        r = model.ik(T, q_prev, tool_offset=tool, n_seeds=0)  # no random seeds: stay on the branch
        if not r.success:
            raise PlanningError(
                f"{model.name} cartesian line: IK failed at {s:.4f} of {distance:.4f} m "
                f"(position error {r.pos_err_m * 1e3:.2f} mm, rotation {math.degrees(r.rot_err_rad):.2f} deg): "
                "the line leaves the workspace or the joint limits; shorten it or start elsewhere")
        jump = np.abs(r.q - q_prev)
        if jump.max() > max_jump:
            j = int(jump.argmax())
            raise PlanningError(
                f"{model.name} cartesian line: joint {model.joint_names[j]} jumps {jump[j]:.3f} rad "
                f"(> {max_jump} rad) at {s:.4f} m: a singularity or branch flip; use a smaller step or another start")
        report = model.collision_report(r.q, obstacles)
        if report.in_collision:
            raise PlanningError(f"{model.name} cartesian line: blocked at {s:.4f} m by {report}")
        path.append(r.q)
        q_prev = r.q
    return path


# -- helpers -----------------------------------------------------------------------------
def _set_limits(inp: ruckig.InputParameter, limits: MotionLimits) -> None:
    inp.max_velocity = limits.velocity
    inp.max_acceleration = limits.acceleration
    inp.max_jerk = limits.jerk


def _check_positions(name: str, q: np.ndarray, limits: MotionLimits) -> None:
    if limits.q_min is None:
        return
    bad = (q < limits.q_min - _POS_SLACK) | (q > limits.q_max + _POS_SLACK)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SafetyStop(f"{name}: {limits.joint(i)} = {q[i]:.4f} rad is outside its limits "
                         f"[{limits.q_min[i]:.4f}, {limits.q_max[i]:.4f}] rad; motion refused")


def _check_speeds(name: str, dq: np.ndarray, limits: MotionLimits) -> None:
    bad = np.abs(dq) > limits.velocity
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SafetyStop(f"{name}: {limits.joint(i)} speed {dq[i]:.4f} rad/s exceeds its limit "
                         f"{limits.velocity[i]:.4f} rad/s; motion refused")


def _check_extrema(traj: ruckig.Trajectory, limits: MotionLimits) -> None:
    """Ruckig's community edition ignores position limits: check where the path goes."""
    if limits.q_min is None:
        return
    for i, ext in enumerate(traj.position_extrema):
        if ext.min < limits.q_min[i] - _POS_SLACK or ext.max > limits.q_max[i] + _POS_SLACK:
            raise SafetyStop(
                f"trajectory: {limits.joint(i)} would pass [{ext.min:.4f}, {ext.max:.4f}] rad, outside "
                f"its limits [{limits.q_min[i]:.4f}, {limits.q_max[i]:.4f}] rad (overshoot from the "
                "current velocity); motion refused")


def _check_start(T0: np.ndarray, T_fk: np.ndarray) -> None:
    # 1 mm / 0.01 rad: a start pose that far from q_start means the caller mixed up frames.
    dp = float(np.linalg.norm(T0[:3, 3] - T_fk[:3, 3]))
    da = rotation_angle(T0[:3, :3].T @ T_fk[:3, :3])
    if dp > 1e-3 or da > 1e-2:
        raise PlanningError(f"cartesian line: T_start is {dp * 1e3:.2f} mm / {math.degrees(da):.2f} deg "
                            "from the TCP pose at q_start; pass the pose of the same TCP (or None)")


def _unit(name: str, v) -> np.ndarray:
    v = as_vector(name, v, 3)
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > 1e-3:
        raise PlanningError(f"{name} must be a unit vector, got {v.tolist()} (norm {norm:.4f})")
    return v / norm
