"""The Panda bridge's own safety envelope: the second line of defence, inside the bridge process.

The supervisor's ``SafeArm`` checks every command before it leaves; the bridge checks again,
with the same limits from the same config (``config/safety_limits.py``) and the same checks
(``planning/envelope.py``), so that a command from a buggy or foreign supervisor cannot take
the arm out of the cell's envelope:
- a servo setpoint: joint limits, the step from the previous setpoint at the nominal period
  (joint speed and tool-point speed), the flange and camera in the workspace box, the body
  (links, camera) clear of the floor, the static obstacles and itself;
- a joint move: the very trajectory the generator will run (Ruckig, with the config's
  velocity, acceleration and jerk limits), sampled and checked like a setpoint;
- a linear move: every waypoint of its line.
Velocity, acceleration and jerk of the motion itself are bounded by the motion generator,
whose Ruckig limits are the config's (``cell bridge panda`` builds them from
``panda.joint_limits``). A refusal raises ``LimitViolation``; the bridge answers it.
Thread-safe: servo callbacks and command threads share one envelope under a lock.
"""

import threading
import time

import numpy as np

from config.safety_limits import panda_safety_limits
from config.schema import CellConfig
from core.errors import LimitViolation
from planning.envelope import Envelope
from planning.trajectories import MotionLimits, plan_joint_trajectory

# A setpoint stream is continuous while setpoints come faster than this many nominal periods;
# after a pause the next step is judged from the generator's own setpoint.
SERVO_CONTINUITY_PERIODS = 10
TRAJECTORY_SAMPLE_S = 0.01  # joint moves: check the planned trajectory this often (s)

__all__ = ["BridgeEnvelope", "LimitViolation"]


class BridgeEnvelope:
    """The config's Panda limits, checked on every setpoint and command the bridge takes."""

    def __init__(self, config: CellConfig):
        self.limits = panda_safety_limits(config)
        self.envelope = Envelope(self.limits)
        self._lock = threading.Lock()
        self._last: tuple[np.ndarray, float] | None = None  # last accepted setpoint, monotonic s

    def check_servo(self, q, q_generator: np.ndarray, now_s: float | None = None) -> np.ndarray:
        """One streamed setpoint; ``q_generator``: the motion generator's setpoint now (rad)."""
        now = time.monotonic() if now_s is None else now_s
        dt = self.limits.servo_dt_s
        with self._lock:
            continuous = self._last is not None and now - self._last[1] <= SERVO_CONTINUITY_PERIODS * dt
            q_prev = self._last[0] if continuous else np.asarray(q_generator, float)
            q = self.envelope.check_setpoint(q_prev, q, dt, "servo setpoint (bridge)")
            self._last = (q, now)
            return q

    def end_stream(self) -> None:
        with self._lock:
            self._last = None

    def check_move(self, q_start, q_target, limits: MotionLimits, speed_scale: float) -> None:
        """The trajectory ``JointMotionGenerator.start_move`` will run, sampled and checked."""
        with self._lock:
            q_target = self.envelope.check_joints(q_target, "move_joints target (bridge)")
            trajectory = plan_joint_trajectory(q_start, q_target, limits.scaled(speed_scale, speed_scale))
            n = max(self.limits.path_samples, int(np.ceil(trajectory.duration / TRAJECTORY_SAMPLE_S)))
            for t in np.linspace(0.0, trajectory.duration, n + 1)[1:]:
                q, _, _ = trajectory.sample(float(t))
                self.envelope.check_configuration(q, f"move_joints (bridge) at {t:.2f} s of {trajectory.duration:.2f} s")

    def check_waypoints(self, waypoints, what: str) -> None:
        with self._lock:
            for k, q in enumerate(waypoints[1:], 1):
                self.envelope.check_configuration(q, f"{what} (bridge) at waypoint {k} of {len(waypoints) - 1}")
