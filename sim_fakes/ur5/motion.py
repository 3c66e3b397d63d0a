"""Kinematic UR5 for the fake controller: the motion modes URScript offers, one tick at a time.

Joint values in rad, speeds rad/s, poses ``[x, y, z, rx, ry, rz]`` (m, rotation
vector) of ``tool0`` in the UR base frame, as RTDE reports them with a zero TCP offset.

- ``movej``: time-optimal joint move (Ruckig; a jerk of 50 x the acceleration makes
  it nearly the trapezoid URScript uses).
- ``movel``: straight tool line with slerped orientation, speed profile by Ruckig on the
  path length, joints by IK seeded from the previous tick.
- ``servoj``: first-order tracking of the streamed target with time constant
  ``lookahead_time`` (the real servoj lags by about that much), speed-limited.
- ``speedj``: joint speeds approached at the given acceleration.
- ``stop``: decelerate every joint at ``a`` to rest; ``halt``: stop in one tick
  (protective stop).

A motion the real controller would refuse (out of limits, IK failure, a servo jump)
raises ``MotionFault``; the controller turns it into a protective stop.
"""

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from core.errors import CellError
from core.transforms import T_to_rotvec, make_T, rotvec_to_T
from planning.kinematics import RobotModel
from planning.trajectories import MotionLimits, plan_joint_trajectory

UR5_SPEED_MAX = np.full(6, np.pi)  # rad/s, every joint of the UR5
SERVO_JUMP_MAX_RAD = 0.5  # a servo target this far from the arm is a fault (C204-like)
STOPPED_SPEED = 1e-4  # rad/s: below this every joint counts as at rest


class MotionFault(Exception):
    """A command the controller refuses; the message says why."""


class UR5Motion:
    """The arm's state and its current motion mode."""

    def __init__(self, model: RobotModel, q0, dt: float):
        self.model, self.dt = model, float(dt)
        self.q = np.array(q0, float)
        self.dq = np.zeros(6)
        self.target_q = self.q.copy()
        self.mode = "idle"
        self._traj = self._line = None
        self._t = 0.0
        self._servo = (self.q.copy(), 0.1)
        self._speed = (np.zeros(6), 1.0)
        self._decel = 1.0

    @property
    def moving(self) -> bool:
        """A move or stop is still running (servo and speed modes never finish by themselves)."""
        return self.mode in ("movej", "movel", "stop")

    # -- commands ------------------------------------------------------------------
    def movej(self, q, v: float, a: float) -> None:
        q = self._within_limits(np.asarray(q, float), "movej target")
        limits = MotionLimits(np.full(6, _positive(v, "v")), np.full(6, _positive(a, "a")), np.full(6, 50.0 * a))
        self._traj = _planned(self.q, q, limits, np.clip(self.dq, -limits.velocity, limits.velocity))
        self._t, self.mode = 0.0, "movej"

    def movel(self, pose6, v: float, a: float) -> None:
        T0, T1 = self.model.fk(self.q), rotvec_to_T(pose6)
        length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        if length < 1e-6:  # pure rotation: v and a act on the angle (rad)
            length = max(float(Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).magnitude()), 1e-6)
        limits = MotionLimits([_positive(v, "v")], [_positive(a, "a")], [50.0 * a])
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
        self._traj = _planned([0.0], [length], limits)
        self._line = (T0[:3, 3], T1[:3, 3], slerp, length)
        self._t, self.mode = 0.0, "movel"

    def servoj(self, q, lookahead_time: float) -> None:
        q = self._within_limits(np.asarray(q, float), "servoj target")
        jump = float(np.max(np.abs(q - self.q)))
        if jump > SERVO_JUMP_MAX_RAD:
            raise MotionFault(f"servoj target is {jump:.3f} rad from the arm (more than {SERVO_JUMP_MAX_RAD} rad)")
        self._servo = (q, max(float(lookahead_time), self.dt))
        self.mode = "servo"

    def speedj(self, qd, a: float) -> None:
        self._speed = (np.clip(np.asarray(qd, float), -UR5_SPEED_MAX, UR5_SPEED_MAX), _positive(a, "a"))
        self.mode = "speed"

    def stop(self, a: float) -> None:
        """Decelerate to rest at ``a`` rad/s^2 (stopj, servo_stop, speed_stop, watchdog)."""
        if self.mode == "idle":
            return
        self._decel, self.mode = max(float(a), 0.1), "stop"

    def halt(self) -> None:
        """Stand still now (protective and emergency stops)."""
        self.dq[:] = 0.0
        self.target_q = self.q.copy()
        self.mode = "idle"

    # -- time ----------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one controller period; raises MotionFault when the motion must stop."""
        q_prev = self.q.copy()
        getattr(self, f"_step_{self.mode}")()
        self.dq = (self.q - q_prev) / self.dt

    def _step_idle(self) -> None:
        self.target_q = self.q.copy()

    def _step_movej(self) -> None:
        self._t += self.dt
        q, _, _ = self._traj.sample(self._t)
        self.q[:] = self.target_q[:] = q
        if self._t >= self._traj.duration:
            self.mode = "idle"

    def _step_movel(self) -> None:
        self._t += self.dt
        (s,), _, _ = self._traj.sample(self._t)
        p0, p1, slerp, length = self._line
        u = min(s / length, 1.0)
        T = make_T(slerp([u]).as_matrix()[0], p0 + u * (p1 - p0))
        result = self.model.ik(T, q_seed=self.q, n_seeds=0)
        if not result.success:
            raise MotionFault(f"movel: no inverse kinematics for pose {T_to_rotvec(T).round(4).tolist()}")
        self.q[:] = self.target_q[:] = self._within_limits(result.q, "movel")
        if self._t >= self._traj.duration:
            self.mode = "idle"

    def _step_servo(self) -> None:
        target, tau = self._servo
        step = (target - self.q) * min(1.0, self.dt / tau)
        self.q += np.clip(step, -UR5_SPEED_MAX * self.dt, UR5_SPEED_MAX * self.dt)
        self.target_q = target.copy()

    def _step_speed(self) -> None:
        qd, a = self._speed
        self.dq = self.dq + np.clip(qd - self.dq, -a * self.dt, a * self.dt)
        self.q += self._within_limits(self.q + self.dq * self.dt, "speedj") - self.q
        self.target_q = self.q.copy()

    def _step_stop(self) -> None:
        dq = self.dq - np.clip(self.dq, -self._decel * self.dt, self._decel * self.dt)
        self.q += dq * self.dt
        self.target_q = self.q.copy()
        if np.all(np.abs(dq) < STOPPED_SPEED):
            self.mode = "idle"

    # -- helpers -------------------------------------------------------------------------
    def _within_limits(self, q: np.ndarray, what: str) -> np.ndarray:
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise MotionFault(f"{what}: {q.tolist()} is not 6 finite joint values")
        if not self.model.within_limits(q):
            raise MotionFault(f"{what}: {np.round(q, 4).tolist()} is outside the joint limits")
        return q


def _planned(q0, q1, limits: MotionLimits, dq0=None):
    try:
        return plan_joint_trajectory(q0, q1, limits, dq0)
    except CellError as e:  # planning refuses what the controller would refuse
        raise MotionFault(str(e)) from e


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not value > 0.0:
        raise MotionFault(f"{name}={value} must be > 0")
    return value
