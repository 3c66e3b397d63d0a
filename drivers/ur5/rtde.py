"""The UR5 through ur_rtde 1.6.5: the ``Arm`` interface, servo streaming, guarded moves,
protective-stop recovery and bounded reconnection.

Frames and units: joints in rad (rad/s); poses ``T_base_tool`` are tool0 in the UR base
frame (4x4, m), converted from UR rotation vectors at this edge.

Threading: ur_rtde's control interface is not thread-safe, so every call here must
come from one thread (the control thread); blocking calls take timeouts, and only
the main thread gets hard deadlines around ur_rtde constructors (drivers/ur5/deadline.py).

Moves are sent asynchronously and then polled here, so a move that does not arrive
ends in a ``stopJ`` and ``DeviceTimeout`` after ``timeout_s`` instead of ur_rtde's
300 s internal wait. The RTDE watchdog is armed for blocking moves as for streams (the
polls kick it), so a client that stalls mid-move stops the arm. ``stop()`` may come from
any thread: it goes straight to the controller (servoStop for a stream, stopJ for a move;
calls on the control interface are serialised by the link) and the interrupted move or
stream ends with ``SafetyStop``. Fault behaviour per case: docs/ur5.md.
"""

import time

import numpy as np

from config.schema import UR5Config
from core.errors import DeviceError, DeviceTimeout, SafetyStop
from core.transforms import T_to_rotvec, rotation_angle
from drivers.interfaces import Arm, Health, JointState, SafetyState, ToolPose
from drivers.ur5.codes import RobotMode, mode_name
from drivers.ur5.guarded import GuardedMove, GuardedMoveResult, Predicate, plan_line, run_guarded_move
from drivers.ur5.link import Link, LinkLost, ScriptStopped, URState
from drivers.ur5.recovery import recover_controller
from drivers.ur5.stream import ServoStream
from planning.kinematics import RobotModel, load_ur5
from planning.trajectories import MotionLimits

POLL_S = 0.004  # polling period while a move runs (s); every poll also feeds the watchdog
ARRIVED_RAD, ARRIVED_M, ARRIVED_RAD_ORIENT = 2e-3, 5e-4, 5e-3  # target reached (joint, position, angle)
AT_REST_RAD_S = 2e-3
LINEAR_ACCEL_M_S2 = 1.2  # moveL tool acceleration at speed_scale 1 (URScript default)
UR_JOINT_SPEED_MAX, UR_JOINT_ACCEL_MAX = 3.14, 40.0  # what ur_rtde's moveJ accepts (rad/s, rad/s^2)


class UR5RTDEArm(Arm):
    """A UR5 reached over RTDE at ``config.host``."""

    n_dof = 6

    def __init__(self, config: UR5Config, *, name: str = "ur5", model: RobotModel | None = None):
        super().__init__(name)
        self.config = config
        lim = config.joint_limits
        self.model = model or load_ur5(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max, model=config.model)
        self.limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max,
                                   tuple(self.model.joint_names))
        self.dt = 1.0 / config.rtde_frequency_hz
        self.link: Link | None = None
        self.stream: ServoStream | None = None
        self.counters = {"reconnects": 0, "links_lost": 0, "script_uploads": 0, "recoveries": 0}
        self._stops = 0  # stop() calls so far: a blocking move that sees it change was stopped

    # -- connection ----------------------------------------------------------------------------
    def _connect(self) -> None:
        c = self.config
        self.link = Link(c.host, frequency_hz=c.rtde_frequency_hz, connect_timeout_s=c.connect_timeout_s,
                         liveness_timeout_s=c.liveness_timeout_s,
                         remote_control_check=c.remote_control_check)

    def _close(self) -> None:
        self._end_stream()
        if self.link is not None:
            self.link.close(release_timeout_s=self.config.link_release_timeout_s)
        self.link = None

    def reconnect(self) -> None:
        """Rebuild the link, up to ``reconnect_retries`` attempts; DeviceError naming the last failure."""
        self.require_connected()
        c, last = self.config, None
        self._end_stream()
        for attempt in range(1, c.reconnect_retries + 1):
            if self.link is not None:
                self.link.lost = self.link.lost or "reconnect requested"
                self.link.close(release_timeout_s=c.link_release_timeout_s)
                self.link = None
            try:
                self._connect()
                self.counters["reconnects"] += 1
                return
            except DeviceError as e:
                last = e
            if attempt < c.reconnect_retries:
                time.sleep(c.reconnect_backoff_s * attempt)
        raise DeviceError(f"{self.name}: reconnect to {c.host} failed after {c.reconnect_retries} attempts; "
                          f"last error: {last}")

    def io_thread_ids(self) -> list[int]:
        """Linux thread ids of ur_rtde's receive threads for the current link (new after reconnect).

        A real-time control loop should run them above its own priority: ur_rtde busy-waits
        for the script's ready flag, which only these threads can update.
        """
        return list(self.link.io_thread_ids) if self.link is not None else []

    def _health(self) -> Health:
        try:
            state = self._state()
        except DeviceError as e:
            return Health(False, "link_lost", str(e), dict(self.counters))
        ok = state.safety.can_move
        return Health(ok, state.safety.value, "" if state.program_running else "control script not running",
                      dict(self.counters))

    # -- state ------------------------------------------------------------------------------
    def _state(self) -> URState:
        self.require_connected()
        if self.link is None:
            raise LinkLost(f"{self.name}: no RTDE link; call reconnect()")
        was_lost = bool(self.link.lost)
        try:
            return self.link.checked_state()
        except LinkLost:
            self.counters["links_lost"] += not was_lost
            raise

    def joint_state(self) -> JointState:
        s = self._state()
        return JointState(s.t_ns, s.q, s.dq)

    def tool_pose(self) -> ToolPose:
        s = self._state()
        return ToolPose(s.t_ns, self.model.fk(s.q))  # the cell's kinematics: the same frames as planning

    def external_force(self) -> np.ndarray:
        return self._state().tcp_force

    def safety_state(self) -> SafetyState:
        if not self.connected or self.link is None:
            return SafetyState.DISCONNECTED
        try:
            return self._state().safety
        except LinkLost:
            return SafetyState.DISCONNECTED

    def _ready(self) -> URState:
        """State checked for motion. A script stopped while the robot stayed running in normal
        safety mode (the idle watchdog, a stop) is re-uploaded; anything else needs recover()."""
        state = self._state()
        if state.safety.can_move and not state.program_running:
            if state.robot_mode != RobotMode.RUNNING:
                raise SafetyStop(f"{self.name}: robot mode {mode_name(RobotMode, state.robot_mode)} (powered off "
                                 "or brakes held); the operator must call recover(operator_ack=True)")
            recover_controller(self.link, state, self.config.recovery_timeout_s, operator=False)
            self.counters["script_uploads"] += 1
            state = self._state()
        self.link.check_motion_allowed(state)
        return state

    # -- blocking moves -----------------------------------------------------------------------
    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        target = self._joint_target(q)
        self._check_scale(speed_scale)
        self._end_stream()
        self._ready()
        lim = self.config.joint_limits
        v = min(speed_scale * min(lim.dq_max), UR_JOINT_SPEED_MAX)
        a = min(speed_scale * min(lim.ddq_max), UR_JOINT_ACCEL_MAX)
        stops = self._stops
        self._arm_watchdog()
        self._send_move(self.link.ctrl.moveJ, target.tolist(), v, a, True)
        state = self._await(stops, lambda s: np.max(np.abs(s.q - target)) < ARRIVED_RAD, timeout_s,
                            f"moveJ to {np.round(target, 4).tolist()}")
        return JointState(state.t_ns, state.q, state.dq)

    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        T = np.asarray(T_base_tool, float)
        self._check_scale(speed_scale)
        start = self._ready()
        solution = self.model.ik(T, q_seed=start.q)
        if not solution.success:
            raise SafetyStop(f"{self.name}: pose out of reach (IK residual {solution.pos_err_m * 1e3:.1f} mm, "
                             f"{np.degrees(solution.rot_err_rad):.1f} deg); nothing was sent; choose a reachable pose")
        if not linear:
            return self.move_joints(solution.q, speed_scale=speed_scale, timeout_s=timeout_s)
        self._end_stream()
        v, a = speed_scale * self.config.max_tcp_speed_m_s, speed_scale * LINEAR_ACCEL_M_S2
        stops = self._stops
        self._arm_watchdog()
        self._send_move(self.link.ctrl.moveL, T_to_rotvec(T).tolist(), v, a, True)

        def arrived(s: URState) -> bool:
            Ts = self.model.fk(s.q)
            return (np.linalg.norm(Ts[:3, 3] - T[:3, 3]) < ARRIVED_M
                    and rotation_angle(Ts[:3, :3].T @ T[:3, :3]) < ARRIVED_RAD_ORIENT)
        state = self._await(stops, arrived, timeout_s, f"moveL to {np.round(T[:3, 3], 4).tolist()} m")
        return JointState(state.t_ns, state.q, state.dq)

    def _arm_watchdog(self) -> None:
        """The controller stops the program when the polls (which kick it) stall. The receive
        stream lags the control interface by a tick or more, so a script the watchdog stopped
        just before ``_ready()`` looked is found here: re-uploaded once, then armed again."""
        if self.link.call(self.link.ctrl.setWatchdog, self.config.watchdog_min_frequency_hz):
            return
        try:
            self.link.explain_refusal("setWatchdog()")
        except ScriptStopped:
            self._ready()
            if not self.link.call(self.link.ctrl.setWatchdog, self.config.watchdog_min_frequency_hz):
                self.link.explain_refusal("setWatchdog()")

    def _await(self, stops: int, arrived, timeout_s: float, what: str) -> URState:
        """Poll until ``arrived`` and at rest; on timeout stop the arm and raise DeviceTimeout;
        when ``stop()`` was called since ``stops`` was read, raise SafetyStop."""
        deadline = time.monotonic() + timeout_s
        ctrl = self.link.ctrl
        while True:
            state = self.link.read()
            if self._stops != stops:
                raise SafetyStop(f"{self.name}: {what} was interrupted by stop(); the arm was stopped at "
                                 f"{np.round(state.q, 4).tolist()}")
            self.link.check_motion_allowed(state)
            running = self.link.call(ctrl.getAsyncOperationProgressEx).isAsyncOperationRunning()
            if not running and arrived(state) and np.all(np.abs(state.dq) < AT_REST_RAD_S):
                return state
            if time.monotonic() > deadline:
                self._stop_motion()
                raise DeviceTimeout(f"{self.name}: {what} did not finish within {timeout_s} s "
                                    f"(arm at {np.round(state.q, 4).tolist()}); the arm was stopped")
            self.link.call(ctrl.kickWatchdog)
            time.sleep(POLL_S)

    # -- streaming ------------------------------------------------------------------------------
    @property
    def streaming(self) -> bool:
        """A servoJ stream (paced by this process, at the RTDE rate) is active."""
        stream = self.stream
        return stream is not None and stream.active

    def servo_stream(self, speed_scale: float = 1.0) -> ServoStream:
        """A started servoJ stream (Ruckig inside, its velocity and acceleration limits scaled by
        ``speed_scale`` in (0, 1]); the caller steps it once per cycle."""
        self._check_scale(speed_scale)
        self._end_stream()
        c = self.config
        limits = self.limits.scaled(speed_scale, speed_scale) if speed_scale != 1.0 else self.limits
        for attempt in (1, 2):  # once more when the script stopped just after the state was read
            start = self._ready()
            stream = ServoStream(self.link, limits, dt=self.dt, lookahead_s=c.servo_lookahead_s,
                                 gain=c.servo_gain, watchdog_hz=c.watchdog_min_frequency_hz,
                                 stop_deceleration=c.stop_deceleration_rad_s2)
            try:
                stream.start(start)
                break
            except ScriptStopped:
                if attempt == 2:
                    raise
        self.stream = stream
        return stream

    def servo_joints(self, q) -> None:
        """One setpoint (rad) of a caller-paced stream; starts the stream on first use."""
        target = self._joint_target(q)
        if self.stream is None or not self.stream.active:
            self.servo_stream()
        self.stream.read()
        self.stream.send(target)

    def guarded_move(self, direction_base, predicate: Predicate, *, speed_m_s: float, max_travel_m: float,
                     pace=None) -> GuardedMoveResult:
        """Advance tool0 along ``direction_base`` (base frame) until ``predicate(state)`` fires.

        ``speed_m_s`` is capped by ``max_tcp_speed_m_s``. Returns with the arm held at rest;
        raises SafetyStop on a protective stop, LinkLost on a link failure during the move.
        """
        if not 0 < speed_m_s <= self.config.max_tcp_speed_m_s:
            raise SafetyStop(f"{self.name}: guarded speed {speed_m_s} m/s must be in (0, "
                             f"{self.config.max_tcp_speed_m_s}] (ur5.max_tcp_speed_m_s); move refused")
        self._end_stream()
        path = plan_line(self.model, self._ready().q, direction_base, max_travel_m)  # before the watchdog runs
        stream = self.servo_stream()
        move = GuardedMove(stream, self.model, stream.read(), direction_base, predicate, speed_m_s=speed_m_s,
                           max_travel_m=max_travel_m, accel_m_s2=self.config.guarded_acceleration_m_s2, path=path)
        return run_guarded_move(stream, move, pace)

    def _end_stream(self) -> None:
        """Finish an active stream; when the link or the script is gone the controller has
        already stopped the arm, and there is nothing left to send."""
        stream, self.stream = self.stream, None
        if stream is not None and stream.active:
            try:
                stream.finish()
            except (LinkLost, ScriptStopped, SafetyStop):
                stream.active = False

    # -- stopping and recovery --------------------------------------------------------------------
    def stop(self) -> None:
        """Decelerate to rest now, from any thread: servoStop for an active stream, else stopJ, straight
        to the controller. With a lost link there is nothing to send (the watchdog stops the arm)."""
        self.require_connected()
        self._stops += 1
        link, stream = self.link, self.stream
        if link is None or link.lost:
            return
        try:
            if stream is not None and stream.active:
                stream.active = False  # the control thread's next send() is refused
                link.call(link.ctrl.servoStop, self.config.stop_deceleration_rad_s2)
            else:
                self._stop_motion()
        except (LinkLost, ScriptStopped, SafetyStop):
            pass  # already stopped by the controller; safety_state() tells which way

    def _stop_motion(self) -> None:
        state = self.link.read()
        self.link.check_alive(state)
        if state.program_running and state.safety.can_move:
            self.link.call(self.link.ctrl.stopJ, self.config.stop_deceleration_rad_s2, False)

    def recover(self, *, operator_ack: bool = False) -> URState:
        """Leave a protective stop (unlock + re-upload the script) when the operator allows it."""
        if not (operator_ack or self.config.allow_auto_recovery):
            raise SafetyStop(f"{self.name}: recovery needs the operator: inspect the cell and call "
                             "recover(operator_ack=True), or set ur5.allow_auto_recovery")
        state = self._state()
        recover_controller(self.link, state, self.config.recovery_timeout_s, operator=True)
        self.counters["recoveries"] += 1
        return self._ready()

    # -- checks ----------------------------------------------------------------------------------
    def _joint_target(self, q) -> np.ndarray:
        self.require_connected()
        q = np.asarray(q, float)
        self.model.check_joint_limits(q)
        return q

    def _check_scale(self, speed_scale: float) -> None:
        if not 0 < speed_scale <= 1:
            raise SafetyStop(f"{self.name}: speed_scale={speed_scale} must be in (0, 1]")

    def _send_move(self, method, *args) -> None:
        """Send an asynchronous move. A script that stopped after the last state was read (the
        receive stream can lag the control interface) is re-uploaded once and the move resent."""
        for attempt in (1, 2):
            if self.link.call(method, *args):
                return
            try:
                self.link.explain_refusal(f"{method.__name__}()")
            except ScriptStopped:
                if attempt == 2:
                    raise
                self._ready()
