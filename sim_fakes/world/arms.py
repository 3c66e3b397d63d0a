"""Fake UR5 and Panda: joint-space kinematic models that follow commands within
their velocity, acceleration and jerk limits, in simulated time.

A blocking move plans a time-optimal Ruckig trajectory, advances the simulated
clock by its duration and lands on the target; a streamed setpoint must be
reachable within one period at the velocity limit. Anything beyond the joint
limits is refused with ``SafetyStop`` before the model moves.
"""

import numpy as np

from config.schema import JointLimits
from core.errors import DeviceTimeout, SafetyStop
from drivers.interfaces import Arm, Health, JointState, SafetyState, ToolPose
from planning.kinematics import RobotModel
from planning.lines import follow_line, line_poses
from planning.trajectories import MotionLimits, plan_joint_trajectory
from sim_fakes.world.clock import SimClock

SERVO_SLACK = 1.05  # streamed steps may exceed dq_max * dt by 5 %: the setpoint grid is discrete


class SimArm(Arm):
    """A simulated arm; poses are in its own base frame."""

    def __init__(self, name: str, model: RobotModel, limits: JointLimits, clock: SimClock,
                 q_home, *, servo_dt_s: float = 0.002):
        super().__init__(name)
        self.model, self.limits, self.clock, self.servo_dt_s = model, limits, clock, servo_dt_s
        self.n_dof = model.n_dof
        self._q = self._checked(q_home, "q_home")
        self._dq = np.zeros(self.n_dof)
        self._safety = SafetyState.NORMAL

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        pass

    def _health(self) -> Health:
        return Health(ok=self._safety.can_move, state=self._safety.value)

    def _checked(self, q, field: str = "q") -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_dof,) or not np.all(np.isfinite(q)):
            raise SafetyStop(f"{self.name}: {field}={q.tolist()} must be {self.n_dof} finite joint angles (rad)")
        lo, hi = np.asarray(self.limits.q_min), np.asarray(self.limits.q_max)
        bad = np.flatnonzero((q < lo) | (q > hi))
        if bad.size:
            j = bad[0]
            raise SafetyStop(f"{self.name}: {field}[{j}] ({self.model.joint_names[j]}) = {q[j]:.4f} rad is outside "
                             f"the joint limits [{lo[j]:.4f}, {hi[j]:.4f}]; command a reachable configuration")
        return q

    def _require_motion_allowed(self) -> None:
        self.require_connected()
        if not self._safety.can_move:
            raise SafetyStop(f"{self.name}: safety state is {self._safety.value}; recover before moving")

    def joint_state(self) -> JointState:
        self.require_connected()
        return JointState(self.clock.now_ns(), self._q.copy(), self._dq.copy())

    def tool_pose(self) -> ToolPose:
        self.require_connected()
        return ToolPose(self.clock.now_ns(), self.model.fk(self._q))

    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        self._require_motion_allowed()
        target = self._checked(q)
        if not 0 < speed_scale <= 1:
            raise SafetyStop(f"{self.name}: speed_scale={speed_scale} must be in (0, 1]")
        lim = self.limits
        limits = MotionLimits(np.asarray(lim.dq_max) * speed_scale, np.asarray(lim.ddq_max) * speed_scale,
                              np.asarray(lim.dddq_max), np.asarray(lim.q_min), np.asarray(lim.q_max),
                              tuple(self.model.joint_names))
        trajectory = plan_joint_trajectory(self._q, target, limits)
        if trajectory.duration > timeout_s:
            raise DeviceTimeout(f"{self.name}: the move takes {trajectory.duration:.2f} s, over timeout_s={timeout_s}")
        self.clock.advance(trajectory.duration)
        self._q, self._dq = target, np.zeros(self.n_dof)
        return self.joint_state()

    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        self._require_motion_allowed()
        T = np.asarray(T_base_tool, float)
        if linear:  # along the line, on the branch the arm is on, as a UR's moveL and as SafeArm checks it
            solution = None
            for _, solution in follow_line(self.model, self._q, line_poses(self.model.fk(self._q), T)):
                if not solution.success:
                    break
        else:
            solution = self.model.ik(T, q_seed=self._q)
        if not solution.success:
            raise SafetyStop(f"{self.name}: pose out of reach (IK residual {solution.pos_err_m * 1000:.1f} mm, "
                             f"{np.degrees(solution.rot_err_rad):.1f} deg); choose a reachable pose")
        return self.move_joints(solution.q, speed_scale=speed_scale, timeout_s=timeout_s)

    def servo_joints(self, q) -> None:
        self._require_motion_allowed()
        target = self._checked(q)
        step = np.abs(target - self._q)
        allowed = np.asarray(self.limits.dq_max) * self.servo_dt_s * SERVO_SLACK
        if np.any(step > allowed):
            j = int(np.argmax(step / allowed))
            raise SafetyStop(f"{self.name}: servo step on joint {j} is {step[j]:.5f} rad in {self.servo_dt_s} s, "
                             f"over the velocity limit ({allowed[j]:.5f} rad per period); stream smaller steps")
        self._dq = (target - self._q) / self.servo_dt_s
        self._q = target
        self.clock.advance(self.servo_dt_s)

    def stop(self) -> None:
        self.require_connected()
        self._dq = np.zeros(self.n_dof)

    def safety_state(self) -> SafetyState:
        return self._safety if self.connected else SafetyState.DISCONNECTED

    def trigger_protective_stop(self) -> None:
        """Fault injection for tests: the arm halts and refuses motion until recovered."""
        self._safety, self._dq = SafetyState.PROTECTIVE_STOP, np.zeros(self.n_dof)

    def recover(self) -> None:
        self._safety = SafetyState.NORMAL
