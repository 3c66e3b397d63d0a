"""``SafeArm``: the supervisor's last check before a command leaves for a robot.

It wraps any ``Arm`` (UR5 over RTDE, Panda over Zenoh, simulated) and refuses, with
``LimitViolation`` (a ``SafetyStop`` naming the quantity, its value and its limit),
any command that would
- put a joint outside [q_min, q_max],
- take a tool point out of the workspace box (world frame), checked along the path:
  a linear move by its end points (the box is convex and the points move on straight
  lines), a joint move at ``path_samples`` points of the joint-space straight line
  (Ruckig's time-synchronised profiles stay close to it; the bridge and the
  controller keep their own limits as the second line of defence),
- ask for more than ``max_speed_scale``, or servo faster than ``dq_max`` per joint or
  ``max_tcp_speed_m_s`` at a tool point,
- touch faster than ``max_tcp_speed_m_s`` or with a force cap above
  ``max_contact_force_n``; a measured contact force above the cap stops the arm.
A refused command never reaches the wrapped arm. Reads and ``stop()`` pass through; a
joint-space ``move_pose`` is sent as ``move_joints`` to the checked IK solution.
"""

import math
import time

import numpy as np

from controller.safety_limits import SafetyLimits
from core.errors import SafetyStop
from drivers.interfaces import Arm, Health, JointState, SafetyState, ToolPose
from planning.kinematics import RobotModel

# A servo stream is continuous while setpoints come faster than this many periods;
# after a pause the next step is judged from the measured position.
SERVO_CONTINUITY_PERIODS = 10
_SLACK = 1e-9


class LimitViolation(SafetyStop):
    """A command refused by a safety limit: ``quantity``, the offending ``value`` and the ``limit``."""

    def __init__(self, message: str, *, quantity: str, value, limit):
        super().__init__(message)
        self.quantity, self.value, self.limit = quantity, value, limit


class SafeArm(Arm):
    """``arm`` with ``limits`` enforced; ``model`` is its kinematics (tool frame = the arm's tool).

    Connection state is the wrapped arm's: connect/close pass through.
    """

    def __init__(self, arm: Arm, limits: SafetyLimits, model: RobotModel):
        super().__init__(arm.name)
        if model.n_dof != len(limits.q_min):
            raise ValueError(f"{arm.name}: model has {model.n_dof} joints, limits {len(limits.q_min)}")
        self.arm, self.limits, self.model = arm, limits, model
        self.n_dof = model.n_dof
        self._servo_prev: tuple[np.ndarray, float] | None = None  # last setpoint and its time

    # -- connection: the wrapped arm's ---------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.arm.connected

    def connect(self) -> None:
        self.arm.connect()

    def close(self) -> None:
        self.arm.close()

    def health(self) -> Health:
        return self.arm.health()

    def require_connected(self) -> None:
        self.arm.require_connected()

    def _connect(self) -> None:  # not reached: connect() is the wrapped arm's
        self.arm.connect()

    def _close(self) -> None:
        self.arm.close()

    # -- reads and stop pass through --------------------------------------------------------
    def joint_state(self) -> JointState:
        return self.arm.joint_state()

    def tool_pose(self) -> ToolPose:
        return self.arm.tool_pose()

    def safety_state(self) -> SafetyState:
        return self.arm.safety_state()

    def stop(self) -> None:
        self._servo_prev = None
        self.arm.stop()

    # -- checked commands ---------------------------------------------------------------------
    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        self._check_speed_scale(speed_scale)
        q = self._check_joints(q, "move_joints target")
        self._check_path(self._joint_path(self.arm.joint_state().q, q), "move_joints")
        self._servo_prev = None
        return self.arm.move_joints(q, speed_scale=speed_scale, timeout_s=timeout_s)

    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        self._check_speed_scale(speed_scale)
        T = np.asarray(T_base_tool, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise LimitViolation(f"{self.name}: move_pose target must be a finite 4x4 pose, got {T.tolist()}",
                                 quantity="pose", value=T.tolist(), limit="finite 4x4")
        q_now = self.arm.joint_state().q
        solution = self.model.ik(T, q_seed=q_now)
        if not solution.success:
            raise LimitViolation(
                f"{self.name}: move_pose target is out of reach: IK residual {solution.pos_err_m * 1e3:.2f} mm / "
                f"{math.degrees(solution.rot_err_rad):.2f} deg (tolerance 0.1 mm / 0.06 deg); command refused",
                quantity="reach_error_m", value=solution.pos_err_m, limit=1e-4)
        q = self._check_joints(solution.q, "move_pose IK solution")
        self._servo_prev = None
        if linear:
            self._check_path([q_now, q], "move_pose")
            return self.arm.move_pose(T, linear=True, speed_scale=speed_scale, timeout_s=timeout_s)
        # A joint-space move goes out as the IK solution that was checked, so the path
        # checked is the path commanded (the arm's own IK might pick another branch).
        self._check_path(self._joint_path(q_now, q), "move_pose")
        return self.arm.move_joints(q, speed_scale=speed_scale, timeout_s=timeout_s)

    def servo_joints(self, q, *, now_s: float | None = None) -> None:
        """Check one streamed setpoint against joint, workspace and speed limits.

        ``now_s`` (monotonic s; default now) only decides whether the stream is
        continuous; speeds are judged over the nominal ``servo_dt_s``.
        """
        now = time.monotonic() if now_s is None else now_s
        q = self._check_joints(q, "servo setpoint")
        lim = self.limits
        window = SERVO_CONTINUITY_PERIODS * lim.servo_dt_s
        continuous = self._servo_prev is not None and now - self._servo_prev[1] <= window
        q_prev = self._servo_prev[0] if continuous else self.arm.joint_state().q
        speed = np.abs(q - q_prev) / lim.servo_dt_s
        bad = np.flatnonzero(speed > lim.dq_max + _SLACK)
        if bad.size:
            j = int(bad[0])
            raise LimitViolation(f"{self.name}: servo step on {self._joint(j)} moves at {speed[j]:.4f} rad/s, over "
                                 f"its speed limit {lim.dq_max[j]:.4f} rad/s; command refused",
                                 quantity=f"dq[{j}]", value=float(speed[j]), limit=float(lim.dq_max[j]))
        p_prev, p_next = self._world_points(q_prev), self._world_points(q)
        self._check_points(p_next, "servo setpoint")
        v = np.linalg.norm(p_next - p_prev, axis=1) / lim.servo_dt_s
        i = int(np.argmax(v))
        if v[i] > lim.max_tcp_speed_m_s + _SLACK:
            raise LimitViolation(f"{self.name}: servo step moves {lim.tool_points[i][0]} at {v[i]:.3f} m/s, over the "
                                 f"tool speed limit {lim.max_tcp_speed_m_s:.3f} m/s; command refused",
                                 quantity="tcp_speed_m_s", value=float(v[i]), limit=lim.max_tcp_speed_m_s)
        self.arm.servo_joints(q)
        self._servo_prev = (q, now)

    # -- guarded touches ------------------------------------------------------------------------
    @property
    def max_contact_force_n(self) -> float | None:
        return self.limits.max_contact_force_n

    def check_touch(self, *, speed_m_s: float, max_force_n: float) -> None:
        """Refuse a guarded touch whose approach speed or force cap exceeds the limits."""
        cap = self.limits.max_contact_force_n
        if cap is None:
            raise LimitViolation(f"{self.name} may not touch: it has no contact force limit",
                                 quantity="contact_force_n", value=max_force_n, limit=None)
        if not 0.0 < speed_m_s <= self.limits.max_tcp_speed_m_s:
            raise LimitViolation(f"{self.name}: touch speed {speed_m_s:.3f} m/s is outside (0, "
                                 f"{self.limits.max_tcp_speed_m_s:.3f}] m/s; command refused",
                                 quantity="touch_speed_m_s", value=speed_m_s, limit=self.limits.max_tcp_speed_m_s)
        if not 0.0 < max_force_n <= cap:
            raise LimitViolation(f"{self.name}: touch force cap {max_force_n:.2f} N is outside (0, {cap:.2f}] N; "
                                 "command refused", quantity="contact_force_n", value=max_force_n, limit=cap)

    def check_contact_force(self, force_n: float) -> None:
        """During a touch: a measured contact force (N) above the cap stops the arm, then raises."""
        cap = self.limits.max_contact_force_n
        if cap is None or not force_n <= cap:  # NaN counts as a violation
            self.stop()
            raise LimitViolation(f"{self.name}: contact force {force_n:.2f} N is over the limit {cap} N; arm stopped",
                                 quantity="contact_force_n", value=force_n, limit=cap)

    # -- checks ------------------------------------------------------------------------------
    def _check_speed_scale(self, speed_scale: float) -> None:
        top = self.limits.max_speed_scale
        if not 0.0 < speed_scale <= top:  # NaN fails too
            raise LimitViolation(f"{self.name}: speed_scale {speed_scale} is outside (0, {top}]; command refused",
                                 quantity="speed_scale", value=speed_scale, limit=top)

    def _check_joints(self, q, what: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_dof,) or not np.all(np.isfinite(q)):
            raise LimitViolation(f"{self.name}: {what} must be {self.n_dof} finite joint angles, got {q.tolist()}",
                                 quantity="q", value=q.tolist(), limit=f"{self.n_dof} finite values")
        lo, hi = self.limits.q_min, self.limits.q_max
        bad = np.flatnonzero((q < lo - _SLACK) | (q > hi + _SLACK))
        if bad.size:
            j = int(bad[0])
            raise LimitViolation(f"{self.name}: {what}: {self._joint(j)} = {q[j]:.4f} rad is outside its limits "
                                 f"[{lo[j]:.4f}, {hi[j]:.4f}] rad; command refused",
                                 quantity=f"q[{j}]", value=float(q[j]), limit=(float(lo[j]), float(hi[j])))
        return q

    def _joint_path(self, q0: np.ndarray, q1: np.ndarray) -> list[np.ndarray]:
        s = np.linspace(0.0, 1.0, self.limits.path_samples + 1)
        return [q0 + si * (q1 - q0) for si in s]

    def _check_path(self, path, what: str) -> None:
        for q in path[1:]:  # the start is where the arm already is
            self._check_points(self._world_points(q), what)

    def _world_points(self, q) -> np.ndarray:
        T = self.limits.T_world_base @ self.model.fk(q)
        return self.limits.tool_points_array @ T[:3, :3].T + T[:3, 3]

    def _check_points(self, points: np.ndarray, what: str) -> None:
        box = self.limits.workspace
        lo, hi = np.asarray(box.min), np.asarray(box.max)
        for (name, _), p in zip(self.limits.tool_points, points):
            if box.contains(p):
                continue
            axis = int(np.argmax(np.maximum(lo - p, p - hi)))
            side, bound = ("min", lo[axis]) if p[axis] < lo[axis] else ("max", hi[axis])
            raise LimitViolation(
                f"{self.name}: {what} takes the {name} to world {np.round(p, 4).tolist()} m, outside the workspace: "
                f"{'xyz'[axis]} = {p[axis]:.4f} m beyond {side} {bound:.4f} m (box min {list(box.min)}, max "
                f"{list(box.max)}); command refused",
                quantity=f"{name}.{'xyz'[axis]}_m", value=float(p[axis]), limit=float(bound))

    def _joint(self, j: int) -> str:
        return self.model.joint_names[j] if j < len(self.model.joint_names) else f"joint {j}"
