"""``SafeArm``: the supervisor's envelope around every arm, the one path commands take.

It wraps any ``Arm`` (UR5 over RTDE, Panda over Zenoh, simulated) and refuses, with
``LimitViolation`` (a ``SafetyStop`` naming the quantity, its value and its limit), any
command that would (checks in ``planning/envelope.py``, limits from the config):
- put a joint outside [q_min, q_max];
- take a tool point (tool0, gripper, fingertips; flange, camera) out of the workspace
  box, or any link, the gripper, the fingers or the camera body into the floor, a
  static obstacle or the arm itself, checked along the whole path: a joint move at
  samples of the joint-space line, a linear move at samples of the Cartesian line
  (position interpolated, orientation slerped: tool points off the flange do not move
  on straight lines when the tool turns), a guarded move at every 1 mm waypoint, a
  servo stream at every setpoint;
- ask for more than ``max_speed_scale``, or step faster than ``dq_max`` per joint or
  ``max_tcp_speed_m_s`` at a tool point;
- touch faster than ``max_tcp_speed_m_s``, further than ``max_guarded_travel_m`` or with
  a force cap above ``max_contact_force_n``; a measured force above the cap stops the arm.
A refused command never reaches the wrapped arm. Reads pass through; ``stop()`` goes
straight to the wrapped arm's stop. A joint-space ``move_pose`` is sent as
``move_joints`` to the checked IK solution. Guarded moves and streams: ``safe_motion.py``.
Every path, its checks and its tests: docs/safety.md.
"""

import math
import time

import numpy as np

from config.safety_limits import SafetyLimits
from core.errors import LimitViolation
from drivers.interfaces import Arm, Health, JointState, SafetyState, ToolPose
from planning.envelope import Envelope

# A servo stream is continuous while setpoints come faster than this many periods;
# after a pause the next step is judged from the measured position.
SERVO_CONTINUITY_PERIODS = 10

__all__ = ["LimitViolation", "SafeArm"]


class SafeArm(Arm):
    """``arm`` with ``limits`` enforced; ``model`` (the envelope's: tool boxes attached) is its kinematics.

    Connection state is the wrapped arm's: connect/close pass through.
    """

    def __init__(self, arm: Arm, limits: SafetyLimits):
        super().__init__(arm.name)
        self.arm, self.limits = arm, limits
        self.envelope = Envelope(limits)
        self.model = self.envelope.model
        self.n_dof = self.model.n_dof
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

    def reconnect(self) -> None:
        self.arm.reconnect()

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
        """Straight to the wrapped arm's stop (servoStop / stopJ on the UR5, the bridge's stop)."""
        self._servo_prev = None
        self.arm.stop()

    # -- checked commands ---------------------------------------------------------------------
    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        self._check_speed_scale(speed_scale)
        q = self.envelope.check_joints(q, "move_joints target")
        self.envelope.check_joint_path(self.envelope.joint_path(self.arm.joint_state().q, q), "move_joints")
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
        self._servo_prev = None
        if linear:
            self.envelope.check_line(q_now, T, "linear move_pose")
            return self.arm.move_pose(T, linear=True, speed_scale=speed_scale, timeout_s=timeout_s)
        solution = self.model.ik(T, q_seed=q_now)
        if not solution.success:
            raise LimitViolation(
                f"{self.name}: move_pose target is out of reach: IK residual {solution.pos_err_m * 1e3:.2f} mm / "
                f"{math.degrees(solution.rot_err_rad):.2f} deg (tolerance 0.1 mm / 0.06 deg); command refused",
                quantity="reach_error_m", value=solution.pos_err_m, limit=1e-4)
        q = self.envelope.check_joints(solution.q, "move_pose IK solution")
        # A joint-space move goes out as the IK solution that was checked, so the path
        # checked is the path commanded (the arm's own IK might pick another branch).
        self.envelope.check_joint_path(self.envelope.joint_path(q_now, q), "move_pose")
        return self.arm.move_joints(q, speed_scale=speed_scale, timeout_s=timeout_s)

    def servo_joints(self, q, *, now_s: float | None = None) -> None:
        """Check one streamed setpoint against joint, speed, workspace and body limits.

        ``now_s`` (monotonic s; default now) only decides whether the stream is
        continuous; speeds are judged over the nominal ``servo_dt_s``.
        """
        now = time.monotonic() if now_s is None else now_s
        window = SERVO_CONTINUITY_PERIODS * self.limits.servo_dt_s
        continuous = self._servo_prev is not None and now - self._servo_prev[1] <= window
        q_prev = self._servo_prev[0] if continuous else self.arm.joint_state().q
        q = self.envelope.check_setpoint(q_prev, q, self.limits.servo_dt_s)
        self.arm.servo_joints(q)
        self._servo_prev = (q, now)

    def servo_stream(self, speed_scale: float = 1.0):
        """The wrapped arm's servo stream (its planner's limits scaled by ``speed_scale``) with every
        setpoint checked (``SafeServoStream``)."""
        from controller.safe_motion import SafeServoStream

        self._check_speed_scale(speed_scale)
        if not hasattr(self.arm, "servo_stream"):
            raise TypeError(f"{self.name} has no servo stream of its own; stream with servo_joints()")
        return SafeServoStream(self, self.arm.servo_stream(speed_scale))

    def guarded_move(self, direction_base, predicate, *, speed_m_s: float, max_travel_m: float,
                     max_force_n: float | None = None, contact_force=None, pace=None):
        """Advance the tool along ``direction_base`` until ``predicate(state)`` fires (``safe_motion.py``)."""
        from controller.safe_motion import guarded_move

        self._servo_prev = None
        return guarded_move(self, direction_base, predicate, speed_m_s=speed_m_s, max_travel_m=max_travel_m,
                            max_force_n=max_force_n, contact_force=contact_force, pace=pace)

    # -- guarded touches ------------------------------------------------------------------------
    @property
    def max_contact_force_n(self) -> float | None:
        return self.limits.max_contact_force_n

    def check_touch(self, *, speed_m_s: float, max_force_n: float, max_travel_m: float | None = None) -> None:
        """Refuse a guarded move whose speed, force cap or travel exceeds the limits."""
        lim, cap = self.limits, self.limits.max_contact_force_n
        if cap is None:
            raise LimitViolation(f"{self.name} may not touch: it has no contact force limit",
                                 quantity="contact_force_n", value=max_force_n, limit=None)
        if not 0.0 < speed_m_s <= lim.max_tcp_speed_m_s:
            raise LimitViolation(f"{self.name}: touch speed {speed_m_s:.3f} m/s is outside (0, "
                                 f"{lim.max_tcp_speed_m_s:.3f}] m/s; command refused",
                                 quantity="touch_speed_m_s", value=speed_m_s, limit=lim.max_tcp_speed_m_s)
        if not 0.0 < max_force_n <= cap:
            raise LimitViolation(f"{self.name}: touch force cap {max_force_n:.2f} N is outside (0, {cap:.2f}] N; "
                                 "command refused", quantity="contact_force_n", value=max_force_n, limit=cap)
        top = lim.max_guarded_travel_m
        if max_travel_m is not None and not 0.0 < max_travel_m <= (top if top is not None else math.inf):
            raise LimitViolation(f"{self.name}: guarded travel {max_travel_m:.3f} m is outside (0, {top:.3f}] m "
                                 "(ur5.max_guarded_travel_m); command refused",
                                 quantity="guarded_travel_m", value=max_travel_m, limit=top)

    def check_contact_force(self, force_n: float, cap_n: float | None = None) -> None:
        """During a touch: a measured contact force (N) above the cap stops the arm, then raises."""
        cap = self.limits.max_contact_force_n if cap_n is None else cap_n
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

    def _world_points(self, q) -> np.ndarray:
        return self.envelope.world_points(q)
