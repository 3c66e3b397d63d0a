"""The bridge's command handlers: validated request in, reply fields out.

Each handler blocks until its motion has ended (or was refused) and raises
``CommandFailed(kind, message)`` with an ERROR_KINDS kind otherwise; the bridge core
turns that into a Zenoh error reply. Motions are refused, not queued, while another
runs: the supervisor decides what to stop.
"""

import math

import numpy as np

from core.errors import DeviceError, DeviceTimeout, PlanningError, SafetyStop
from core.transforms import rotation_angle
from drivers.panda.backend import PandaBackend
from drivers.panda.motion import Busy, MotionTicket
from planning.kinematics import RobotModel
from planning.trajectories import cartesian_line

# Beyond a command's own timeout, how long to wait for the control loop to report (s):
# a loop that misses this is dead, and the command ends as a timeout.
LOOP_GRACE_S = 1.0
# Braking from full speed at the Panda's deceleration limits takes ~0.3 s; 2 s is generous.
STOP_TIMEOUT_S = 2.0
RECOVER_TIMEOUT_S = 5.0
# Linear moves: waypoint spacing (m) and how far the target orientation may differ from
# the current one (rad): a linear move translates, it does not turn.
LINE_STEP_M = 0.005
LINE_MAX_TURN_RAD = 0.01
OUTCOME_KINDS = {"stopped": "stopped", "timeout": "timeout", "fault": "fault"}


class CommandFailed(Exception):
    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


class PandaCommands:
    """Runs the five commands against one backend; ``model`` is the Panda's kinematics."""

    def __init__(self, backend: PandaBackend, model: RobotModel, *, max_tcp_speed_m_s: float, envelope=None):
        """``envelope``: the bridge's ``BridgeEnvelope``, which checks every motion before it starts."""
        self.backend, self.model, self.max_tcp_speed_m_s = backend, model, max_tcp_speed_m_s
        self.envelope = envelope

    def run(self, command: str, request: dict) -> dict:
        """Dispatch one command; every library error becomes a CommandFailed."""
        try:
            return getattr(self, command)(**request)
        except CommandFailed:
            raise
        except Busy as exc:
            raise CommandFailed("busy", str(exc)) from exc
        except (SafetyStop, PlanningError) as exc:
            raise CommandFailed("safety", str(exc)) from exc
        except DeviceTimeout as exc:
            raise CommandFailed("timeout", str(exc)) from exc
        except DeviceError as exc:
            raise CommandFailed("fault", str(exc)) from exc

    # -- commands -----------------------------------------------------------------------
    def move_joints(self, q, speed_scale: float, timeout_s: float) -> dict:
        self._require_can_move(speed_scale)
        if self.envelope is not None:
            self.envelope.check_move(self.backend.motion.setpoint()[0], q, self.backend.motion.limits, speed_scale)
        ticket = self.backend.motion.start_move(q, speed_scale, timeout_s)
        return self._await(ticket, timeout_s)

    def move_pose(self, T_base_flange, linear: bool, speed_scale: float, timeout_s: float) -> dict:
        self._require_can_move(speed_scale)
        T = np.asarray(T_base_flange, float).reshape(4, 4)
        q_now, _ = self.backend.motion.setpoint()
        solution = self.model.ik(T, q_seed=q_now)
        if not solution.success:
            raise CommandFailed("safety", f"move_pose target out of reach: IK residual "
                                          f"{solution.pos_err_m * 1e3:.1f} mm, {math.degrees(solution.rot_err_rad):.2f} "
                                          "deg; choose a reachable pose")
        T_now = self.model.fk(q_now)
        distance = float(np.linalg.norm(T[:3, 3] - T_now[:3, 3]))
        if not linear or distance < 1e-6:
            return self.move_joints(solution.q, speed_scale, timeout_s)
        turn = rotation_angle(T_now[:3, :3].T @ T[:3, :3])
        if turn > LINE_MAX_TURN_RAD:
            raise CommandFailed("safety", f"a linear move keeps the orientation, but the target turns {turn:.3f} rad "
                                          f"(limit {LINE_MAX_TURN_RAD} rad); use linear=false or turn first")
        direction = (T[:3, 3] - T_now[:3, 3]) / distance
        waypoints = cartesian_line(self.model, q_now, None, direction, distance, LINE_STEP_M)
        if self.envelope is not None:
            self.envelope.check_waypoints(waypoints, "linear move_pose")
        speed = speed_scale * self.max_tcp_speed_m_s
        ticket = self.backend.motion.start_path(np.array(waypoints), distance / speed, speed_scale, timeout_s)
        return self._await(ticket, timeout_s)

    def stop(self) -> dict:
        ticket = self.backend.motion.stop()
        if not ticket.wait(STOP_TIMEOUT_S):
            raise CommandFailed("timeout", f"the arm did not reach standstill within {STOP_TIMEOUT_S} s")
        q, _ = self.backend.motion.setpoint()
        return {"q": q, "motion": self.backend.motion.phase}

    def recover(self) -> dict:
        self.backend.recover(RECOVER_TIMEOUT_S)
        state = self.backend.state()
        return {"mode": state.mode_name, "q": state.q}

    def gripper(self, **request) -> dict:
        return self.backend.gripper(request)

    # -- helpers --------------------------------------------------------------------------
    def _require_can_move(self, speed_scale: float) -> None:
        if not 0.0 < speed_scale <= 1.0:
            raise CommandFailed("safety", f"speed_scale={speed_scale} must be in (0, 1]")
        reason = self.backend.motion_blocker()
        if reason:
            raise CommandFailed("safety", f"the Panda cannot move: {reason}")

    def _await(self, ticket: MotionTicket, timeout_s: float) -> dict:
        if not ticket.wait(timeout_s + LOOP_GRACE_S):
            self.backend.motion.stop("timeout", "the control loop did not finish the motion in time")
            raise CommandFailed("timeout", f"the {ticket.kind} did not end within {timeout_s + LOOP_GRACE_S:.1f} s; "
                                           "the bridge's control loop is stalled; the arm was told to stop")
        if ticket.outcome != "done":
            raise CommandFailed(OUTCOME_KINDS.get(ticket.outcome, "fault"), ticket.message or ticket.outcome)
        q, _ = self.backend.motion.setpoint()
        return {"q": q, "duration_s": ticket.duration_s}
