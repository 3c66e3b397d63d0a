"""A stand-in for the ``pylibfranka`` 0.21 bindings: the part of their API the bridge's
libfranka backend uses, with a simulated 1 kHz Franka controller behind it.

Mirrored (names and shapes as in the bindings): ``Robot(ip, RealtimeConfig)`` with
``read_once()``, ``start_joint_position_control(ControllerMode)`` -> an active control with
``readOnce() -> (RobotState, Duration)`` and ``writeOnce(JointPositions)``,
``automatic_error_recovery()``; ``RobotState`` (q, dq, tau_J, tau_ext_hat_filtered, O_T_EE,
F_T_EE column-major, O_F_ext_hat_K, robot_mode, current_errors, last_motion_errors);
``Errors`` (one bool per error, falsy when none); ``RobotMode``, ``RealtimeConfig``,
``ControllerMode``; ``NetworkException``, ``ControlException`` (RuntimeError subclasses);
``Gripper(ip)`` with ``read_once()``, ``homing()``, ``move()``, ``grasp()``, ``stop()``.

It is never installed under the name ``pylibfranka``: tests and benchmarks hand it to
``LibfrankaBackend(module=...)``, so a real install is never shadowed.

The simulated controller: ``readOnce`` returns at the next 1 ms tick (like libfranka, the
robot sets the pace); the measured q follows the commanded q one cycle late. A command
that implies a joint speed above the Panda's limits raises ``ControlException``
(joint_motion_generator_velocity_limits_violation) and leaves the robot in reflex mode, as
does ``inject_reflex``. A cycle whose ``writeOnce`` comes after the next tick counts as a
lost packet; ``MAX_LOST`` in a row raise ``communication_constraints_violation``.
``cycles`` records, per control cycle, the period between ticks served and the host's
compute time (readOnce return -> writeOnce), for the benchmark.
"""

import enum
import threading
import time
from types import SimpleNamespace

import numpy as np

from drivers.panda.keys import ERROR_NAMES

PERIOD_S = 0.001
MAX_LOST = 20  # consecutive late setpoints before libfranka's communication reflex (it tolerates a few)
DQ_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
Q_START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
NO_ROBOT_IPS = ("0.0.0.0",)  # addresses at which "nothing answers" (NetworkException at once)


class FrankaException(RuntimeError):
    """Base of the bindings' exceptions."""


class NetworkException(FrankaException):
    pass


class ControlException(FrankaException):
    pass


class RealtimeException(FrankaException):
    pass


class RealtimeConfig(enum.IntEnum):
    kEnforce = 0
    kIgnore = 1


class ControllerMode(enum.IntEnum):
    JointImpedance = 0
    CartesianImpedance = 1


class RobotMode(enum.IntEnum):
    kOther = 0
    kIdle = 1
    kMove = 2
    kGuiding = 3
    kReflex = 4
    kUserStopped = 5
    kAutomaticErrorRecovery = 6


class Errors:
    """One boolean attribute per libfranka error; falsy when none is set."""

    def __init__(self, active=()):
        for name in ERROR_NAMES:
            setattr(self, name, name in active)

    def __bool__(self) -> bool:
        return any(getattr(self, n) for n in ERROR_NAMES)

    def __str__(self) -> str:
        return "[" + ", ".join(n for n in ERROR_NAMES if getattr(self, n)) + "]"


class Duration:
    def __init__(self, seconds: float):
        self._s = seconds

    def to_sec(self) -> float:
        return self._s


class JointPositions:
    def __init__(self, q):
        self.q = list(q)
        self.motion_finished = False


def _flange_pose(q: np.ndarray) -> list[float]:
    """A pose that moves with the joints (column-major), enough for the state conversion."""
    T = np.eye(4)
    T[:3, 3] = [0.3 + 0.1 * np.cos(q[0]), 0.1 * np.sin(q[0]), 0.5 + 0.05 * q[1]]
    return T.flatten(order="F").tolist()


class _Controller:
    """The simulated robot: joints, mode, errors and the 1 kHz clock."""

    def __init__(self):
        self.q, self.dq = Q_START.copy(), np.zeros(7)
        self.mode, self.errors, self.last_motion_errors = RobotMode.kIdle, set(), set()
        self.reflex_next: str | None = None
        self.lock = threading.Lock()
        self._t0 = time.monotonic()

    def state(self):
        ee = _flange_pose(self.q)
        return SimpleNamespace(q=self.q.tolist(), dq=self.dq.tolist(), tau_J=[0.0] * 7,
                               tau_ext_hat_filtered=[0.0] * 7, O_T_EE=ee, F_T_EE=np.eye(4).flatten().tolist(),
                               O_F_ext_hat_K=[0.0] * 6, robot_mode=self.mode, current_errors=Errors(self.errors),
                               last_motion_errors=Errors(self.last_motion_errors),
                               time=Duration(time.monotonic() - self._t0))

    def reflex(self, error: str) -> ControlException:
        self.mode, self.dq = RobotMode.kReflex, np.zeros(7)
        self.errors = self.last_motion_errors = {error}
        return ControlException(f"libfranka: Move command aborted: motion aborted by reflex! [\"{error}\"]")


def _wait_until(t: float) -> None:
    """Sleep, then spin the last 0.2 ms: the stand-in keeps the robot's 1 kHz clock."""
    left = t - time.monotonic()
    if left > 3e-4:
        time.sleep(left - 2e-4)
    while time.monotonic() < t:
        pass


class ActiveControl:
    """A running joint-position control session (``start_joint_position_control``)."""

    def __init__(self, robot: "Robot"):
        self.robot, self.ctrl = robot, robot._ctrl
        self._next_tick = time.monotonic()
        self._last_tick = None
        self._read_at = None
        self._lost = 0
        self._dt = PERIOD_S
        self.finished = False

    def readOnce(self):
        _wait_until(self._next_tick)
        now = time.monotonic()
        period = 0.0 if self._last_tick is None else now - self._last_tick
        self._last_tick, self._read_at = now, now
        self._next_tick = max(self._next_tick + PERIOD_S, now)  # a late host does not get bursts
        with self.ctrl.lock:
            if self.ctrl.reflex_next:
                error, self.ctrl.reflex_next = self.ctrl.reflex_next, None
                raise self.ctrl.reflex(error)
            state = self.ctrl.state()
        self.robot.cycles.append((period, 0.0))
        self._dt = max(1, round(period / PERIOD_S)) * PERIOD_S  # robot time since the last command
        return state, Duration(self._dt if period else 0.0)

    def writeOnce(self, command: JointPositions) -> None:
        now = time.monotonic()
        self.robot.cycles[-1] = (self.robot.cycles[-1][0], now - self._read_at)
        self._lost = self._lost + 1 if now > self._next_tick else 0
        q = np.asarray(command.q, float)
        with self.ctrl.lock:
            if self._lost >= MAX_LOST:
                raise self.ctrl.reflex("communication_constraints_violation")
            dq = (q - self.ctrl.q) / self._dt
            if (np.abs(dq) > DQ_MAX * 1.05).any():
                raise self.ctrl.reflex("joint_motion_generator_velocity_limits_violation")
            self.ctrl.q, self.ctrl.dq = q, dq
            self.ctrl.mode = RobotMode.kIdle if command.motion_finished else RobotMode.kMove
        self.finished = command.motion_finished


class Robot:
    def __init__(self, ip: str, realtime_config: RealtimeConfig = RealtimeConfig.kEnforce):
        if ip in NO_ROBOT_IPS:
            raise NetworkException(f"libfranka: Connection to FCI failed: could not connect to {ip}")
        self.ip, self.realtime_config = ip, realtime_config
        self._ctrl = _Controller()
        self.cycles: list[tuple[float, float]] = []  # (period s, host compute s) per control cycle

    def read_once(self):
        time.sleep(PERIOD_S)  # idle reads also come at the robot's rate
        with self._ctrl.lock:
            return self._ctrl.state()

    def start_joint_position_control(self, mode: ControllerMode) -> ActiveControl:
        with self._ctrl.lock:
            if self._ctrl.mode == RobotMode.kReflex or self._ctrl.errors:
                raise ControlException(f"libfranka: cannot start a motion in reflex mode {self._ctrl.errors}")
        return ActiveControl(self)

    def automatic_error_recovery(self) -> None:
        with self._ctrl.lock:
            self._ctrl.mode, self._ctrl.errors = RobotMode.kIdle, set()

    # -- for tests ---------------------------------------------------------------------
    def inject_reflex(self, error: str = "cartesian_reflex") -> None:
        """The next control cycle ends in this reflex (as a collision would)."""
        self._ctrl.reflex_next = error


class Gripper:
    """The Franka Hand: blocking moves at the commanded speed, interruptible by ``stop()``."""

    MAX_WIDTH = 0.08

    def __init__(self, ip: str):
        if ip in NO_ROBOT_IPS:
            raise NetworkException(f"libfranka gripper: could not connect to {ip}")
        self.width, self.is_grasped = self.MAX_WIDTH, False
        self.object_width: float | None = None  # tests: an object this wide between the jaws
        self._stopped = threading.Event()

    def read_once(self):
        return SimpleNamespace(width=self.width, max_width=self.MAX_WIDTH, is_grasped=self.is_grasped,
                               temperature=30)

    def _travel(self, target: float, speed: float) -> bool:
        """Move the jaws to ``target`` at ``speed``; False when stopped on the way."""
        self._stopped.clear()
        start, t0 = self.width, time.monotonic()
        duration = abs(target - start) / max(speed, 1e-6)
        while time.monotonic() - t0 < duration:
            if self._stopped.wait(0.002):
                return False
            self.width = start + (target - start) * min(1.0, (time.monotonic() - t0) / duration)
        self.width = target
        return True

    def homing(self) -> bool:
        self.is_grasped = False
        return self._travel(0.0, 0.1) and self._travel(self.MAX_WIDTH, 0.1)

    def move(self, width: float, speed: float) -> bool:
        self.is_grasped = False
        return self._travel(min(max(width, 0.0), self.MAX_WIDTH), speed)

    def grasp(self, width: float, speed: float, force: float, epsilon_inner: float = 0.005,
              epsilon_outer: float = 0.005) -> bool:
        stop_at = self.object_width if self.object_width is not None else 0.0
        if not self._travel(max(stop_at, min(width, self.MAX_WIDTH)) if stop_at else width, speed):
            return False
        self.is_grasped = self.object_width is not None and \
            width - epsilon_inner <= self.object_width <= width + epsilon_outer
        return self.is_grasped

    def stop(self) -> bool:
        self._stopped.set()
        return True
