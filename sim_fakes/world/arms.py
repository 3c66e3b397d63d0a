"""Fake UR5 and Panda: joint-space kinematic models that follow commands within
their velocity, acceleration and jerk limits, in simulated time.

A blocking move plans a time-optimal Ruckig trajectory, advances the simulated
clock by its duration and lands on the target; a streamed setpoint must be
reachable within one period at the velocity limit. Anything beyond the joint
limits is refused with ``SafetyStop`` before the model moves.

With a contact model attached (``attach_contact``, done by ``SimCell``) every
blocking-move step (at most ``check_step_rad`` of joint travel apart) and every
servo step checks the arm's bodies against the world: contact above the arm's
stop force, or self-collision, halts the arm where it is, puts it in
``PROTECTIVE_STOP`` (a UR protective stop, a Panda reflex) and raises
``SafetyStop``. Lighter contact is allowed; its force is kept in ``last_contact``.

Kinematic noise (``report_noise``, from ``simulation.kinematic_noise``): the pose an arm
*reports* (``tool_pose``) is its model's forward kinematics times a small rigid error; the
world (camera, fingers, contact) uses ``true_tool_pose``. The error is drawn from the joint
configuration itself (seeded by its bytes), so a resting arm reports one steady pose and a
pose revisited reads the same: a real arm's kinematic error is systematic per configuration.
"""

import hashlib

import numpy as np
from scipy.spatial.transform import Rotation

from config.schema import JointLimits
from core.errors import DeviceTimeout, SafetyStop
from drivers.interfaces import Arm, Health, JointState, SafetyState, ToolPose
from planning.kinematics import RobotModel
from planning.lines import follow_line, line_poses
from planning.trajectories import MotionLimits, plan_joint_trajectory
from sim_fakes.world.clock import SimClock
from sim_fakes.world.contact import ArmContact, ContactState
from sim_fakes.world.force_reading import TCPForceError

LINE_STEP_M = 0.003  # a linear move is checked every 3 mm of tool travel
LINE_SPEED_M_S = 0.25  # tool speed of a linear move at speed_scale 1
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
        self.contact: ArmContact | None = None
        self.stop_force_n, self.stop_name, self.check_step_rad = np.inf, "protective stop", 0.01
        self.last_contact = ContactState()
        self.after_step: list = []  # callbacks after every model step (a grasped object follows the gripper)
        self.stop_reason = ""
        self._noise = (0.0, 0.0, 0)  # (position sigma per axis m, rotation-angle sigma rad, seed)
        self._force_error: TCPForceError | None = None  # set for arms that report a force estimate

    def report_noise(self, position_m: float, rotation_rad: float, seed: int) -> None:
        """Reported poses are off by N(0, position_m) per axis and a rotation of N(0, rotation_rad) (rad) about a random axis."""
        self._noise = (float(position_m), float(rotation_rad), int(seed))

    def report_force(self, error: TCPForceError) -> None:
        """Report the contact force on the arm (``external_force``) with ``error`` on it, as a UR's
        TCP force estimate; arms without it report none."""
        self._force_error = error

    def external_force(self) -> np.ndarray | None:
        """The summed contact force on the arm at its last step (N, base frame), with the reading's error."""
        if self._force_error is None:
            return None
        force = np.zeros(3)
        if self.contact is not None:
            force = self.contact.T_world_base[:3, :3].T @ self.last_contact.force_world
        return self._force_error.apply(force)

    def attach_contact(self, contact: ArmContact, stop_force_n: float, stop_name: str, check_step_rad: float) -> None:
        """Check the world on every step; contact above ``stop_force_n`` (N) stops the arm (``stop_name``)."""
        self.contact, self.stop_force_n, self.stop_name = contact, float(stop_force_n), stop_name
        self.check_step_rad = float(check_step_rad)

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
        """The flange pose the arm reports (its base frame): with the configured kinematic noise."""
        self.require_connected()
        return ToolPose(self.clock.now_ns(), self.model.fk(self._q) @ self._reporting_error(self._q))

    def true_tool_pose(self) -> np.ndarray:
        """Where the flange really is (base frame): what the simulated world uses."""
        return self.model.fk(self._q)

    def _reporting_error(self, q: np.ndarray) -> np.ndarray:
        position_m, rotation_rad, seed = self._noise
        if position_m == 0 and rotation_rad == 0:
            return np.eye(4)
        key = int.from_bytes(hashlib.blake2b(np.asarray(q, np.float64).tobytes(), digest_size=8).digest(), "little")
        rng = np.random.default_rng([seed, key])
        axis = rng.normal(size=3)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.normal(0.0, rotation_rad)).as_matrix()
        T[:3, 3] = rng.normal(0.0, position_m, 3)
        return T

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
        steps = 1 if self.contact is None else max(1, int(np.ceil(2 * np.abs(target - self._q).max() / self.check_step_rad)))
        t_prev = 0.0
        for t in np.linspace(0.0, trajectory.duration, steps + 1)[1:]:
            q = target if t >= trajectory.duration else np.asarray(trajectory.sample(t)[0], float)
            self.clock.advance(t - t_prev)
            t_prev = t
            self._step_to(q, np.zeros(self.n_dof))
        return self.joint_state()

    def _step_to(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Put the model at ``q``, let attached things follow, then judge contact there."""
        q_prev = self._q
        self._q, self._dq = q, dq
        for callback in self.after_step:
            callback()
        if self.contact is None:
            return
        self.last_contact = state = self.contact.evaluate(q)
        worst = state.worst()
        if worst is not None and worst.force_n > self.stop_force_n and not state.self_collision:
            self._q = q = self._stop_point(q_prev, q)  # the real arm stops where the force crosses its limit
            self.last_contact = state = self.contact.evaluate(q, resolve=False)
            worst = state.worst() if state.worst() is not None else worst
        if state.self_collision or (worst is not None and worst.force_n > self.stop_force_n):
            what = "self-collision" if worst is None or worst.force_n <= self.stop_force_n else (
                f"{worst.body} pressed {worst.object} with {worst.force_n:.1f} N ({worst.depth_m * 1000:.1f} mm deep)")
            self._safety, self._dq = SafetyState.PROTECTIVE_STOP, np.zeros(self.n_dof)
            self.stop_reason = f"{self.name}: {self.stop_name}: {what}, above the {self.stop_force_n:.0f} N limit"
            raise SafetyStop(self.stop_reason + "; move away from the contact and recover")

    def _stop_point(self, q_ok: np.ndarray, q_bad: np.ndarray, iterations: int = 10) -> np.ndarray:
        """First configuration between two checked steps where the contact force passes the limit (bisection)."""
        for _ in range(iterations):
            mid = 0.5 * (q_ok + q_bad)
            if self.contact.evaluate(mid, resolve=False).max_force_n > self.stop_force_n:
                q_bad = mid
            else:
                q_ok = mid
        return q_bad

    def mirror_to(self, q) -> ContactState:
        """Put the model at ``q`` as a mirror of an arm driven elsewhere (the fake UR controller):
        attached things follow and contact is evaluated (pushes happen), but nothing is refused here."""
        self._q = self._checked(q)
        for callback in self.after_step:
            callback()
        if self.contact is not None:
            self.last_contact = self.contact.evaluate(self._q)
        return self.last_contact

    def contact_force_base(self) -> np.ndarray:
        """The summed contact force on the arm (N, its base frame) at the last checked step."""
        return self.contact.T_world_base[:3, :3].T @ self.last_contact.force_world if self.contact else np.zeros(3)

    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        self._require_motion_allowed()
        T_goal = np.asarray(T_base_tool, float)
        if not linear:
            return self.move_joints(self._ik(T_goal, self._q).q, speed_scale=speed_scale, timeout_s=timeout_s)
        length, path = self._line_joints(T_goal)
        if self.contact is None:
            return self.move_joints(path[-1], speed_scale=speed_scale, timeout_s=timeout_s)
        return self._move_line(length, path, speed_scale, timeout_s)

    def _line_joints(self, T_goal: np.ndarray) -> tuple[float, list[np.ndarray]]:
        """(length m, joints) of a straight tool line on the arm's current branch, as a UR's moveL and as
        SafeArm checks it (``planning.lines``), one pose per ``LINE_STEP_M`` at most."""
        T0 = self.true_tool_pose()
        length = float(np.linalg.norm(T_goal[:3, 3] - T0[:3, 3]))
        path = []
        poses = line_poses(T0, T_goal, min_samples=max(1, int(np.ceil(length / LINE_STEP_M))))
        for _, r in follow_line(self.model, self._q, poses):
            if not r.success:
                raise SafetyStop(f"{self.name}: the line leaves the reachable workspace (IK residual "
                                 f"{r.pos_err_m * 1000:.1f} mm); choose a reachable line")
            path.append(r.q)
        return length, path

    def _ik(self, T_base_tool: np.ndarray, q_seed, n_seeds: int = 8):
        solution = self.model.ik(T_base_tool, q_seed=q_seed, n_seeds=n_seeds)
        if not solution.success:
            raise SafetyStop(f"{self.name}: pose out of reach (IK residual {solution.pos_err_m * 1000:.1f} mm, "
                             f"{np.degrees(solution.rot_err_rad):.1f} deg); choose a reachable pose")
        return solution

    def _move_line(self, length: float, path: list[np.ndarray], speed_scale: float, timeout_s: float) -> JointState:
        """Step along ``path`` (a straight tool line), contact-checked at every step, at the TCP speed limit."""
        dt = max(length, 1e-9) / len(path) / (LINE_SPEED_M_S * speed_scale)
        if len(path) * dt > timeout_s:
            raise DeviceTimeout(f"{self.name}: the line takes {len(path) * dt:.2f} s, over timeout_s={timeout_s}")
        for q in path:
            self._checked(q)
            self.clock.advance(dt)
            self._step_to(q, np.zeros(self.n_dof))
        return self.joint_state()

    def servo_joints(self, q) -> None:
        self._require_motion_allowed()
        target = self._checked(q)
        step = np.abs(target - self._q)
        allowed = np.asarray(self.limits.dq_max) * self.servo_dt_s * SERVO_SLACK
        if np.any(step > allowed):
            j = int(np.argmax(step / allowed))
            raise SafetyStop(f"{self.name}: servo step on joint {j} is {step[j]:.5f} rad in {self.servo_dt_s} s, "
                             f"over the velocity limit ({allowed[j]:.5f} rad per period); stream smaller steps")
        self.clock.advance(self.servo_dt_s)
        self._step_to(target, (target - self._q) / self.servo_dt_s)

    def stop(self) -> None:
        self.require_connected()
        self._dq = np.zeros(self.n_dof)

    def safety_state(self) -> SafetyState:
        return self._safety if self.connected else SafetyState.DISCONNECTED

    def trigger_protective_stop(self) -> None:
        """Fault injection for tests: the arm halts and refuses motion until recovered."""
        self._safety, self._dq = SafetyState.PROTECTIVE_STOP, np.zeros(self.n_dof)

    def recover(self) -> None:
        self._safety, self.stop_reason = SafetyState.NORMAL, ""
