"""The RTDE link to one UR controller: build the ur_rtde interfaces, read state, judge
liveness, and take the interfaces down without hanging.

Liveness: after a drop ur_rtde's getters keep returning the last values and
``servoJ`` still returns True, so a link is alive only while both interfaces say
``isConnected()`` *and* the controller ``timestamp`` advances (it ticks every 2 ms).

Teardown: destroying an interface joins its receive thread; after a stall that
thread sits in a read with ur_rtde's own 2.5 s deadline (and the control interface
then tries to reconnect), so a stalled link is released only once ur_rtde has let
go of it, or is abandoned (kept referenced, never joined) after ``release_timeout_s``.
"""

import os
import threading
import time
from dataclasses import dataclass

import numpy as np

from core.errors import DeviceError, SafetyStop
from core.transforms import rotvec_to_T
from drivers.interfaces import SafetyState
from drivers.ur5.codes import OPERATOR_HINT, RuntimeState, SafetyMode, mode_name, safety_state_of
from drivers.ur5.deadline import call_with_deadline, probe_controller

# What the supervisor reads each cycle; fewer variables = smaller packages to parse.
RECEIVE_VARIABLES = ["timestamp", "actual_q", "actual_qd", "target_q", "actual_TCP_pose", "actual_TCP_force",
                     "robot_mode", "safety_mode", "runtime_state", "robot_status_bits", "safety_status_bits"]
FLAG_UPLOAD_SCRIPT, FLAG_DISABLE_REMOTE_CONTROL_CHECK = 1, 128
_ABANDONED: list = []  # interfaces whose threads may still block: never destroyed, never joined


def _thread_ids() -> set[int]:
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:  # not Linux: no thread ids to offer
        return set()


class LinkLost(DeviceError):
    """The RTDE link dropped or stalled; the arm is stopped by the controller's watchdog."""


class ScriptStopped(DeviceError):
    """The uploaded control script is not running (watchdog, stop, protective stop)."""


@dataclass(frozen=True)
class URState:
    """One reading: ``t_ns`` (monotonic, host), controller time (s), joints (rad, rad/s),
    the TCP pose ``[x, y, z, rx, ry, rz]`` in the base frame (m, rotation vector; the link
    sets a zero TCP offset, so it is tool0's), modes."""

    t_ns: int
    controller_time_s: float
    q: np.ndarray
    dq: np.ndarray
    target_q: np.ndarray
    tcp_pose6: tuple
    robot_mode: int
    safety_mode: int
    runtime_state: int
    # actual_TCP_force's force part (N, base frame): the controller's estimate of the external
    # force on the tool (a CB3 estimates it from motor currents: an offset of several N).
    tcp_force: np.ndarray | None = None

    @property
    def safety(self) -> SafetyState:
        return safety_state_of(self.safety_mode)

    @property
    def program_running(self) -> bool:
        return self.runtime_state == RuntimeState.PLAYING

    @property
    def T_base_tool(self) -> np.ndarray:
        return rotvec_to_T(self.tcp_pose6)


class Liveness:
    """Tracks when the controller timestamp last advanced."""

    def __init__(self, timeout_s: float):
        self.timeout_ns = int(timeout_s * 1e9)
        self.last_value: float | None = None
        self.last_change_ns = time.monotonic_ns()

    def observe(self, controller_time_s: float, now_ns: int) -> bool:
        """True when the timestamp advanced since the previous observation."""
        if controller_time_s != self.last_value:
            self.last_value, self.last_change_ns = controller_time_s, now_ns
            return True
        return False

    def stale_s(self, now_ns: int) -> float:
        return (now_ns - self.last_change_ns) / 1e9

    def is_stale(self, now_ns: int) -> bool:
        return now_ns - self.last_change_ns > self.timeout_ns


class Link:
    """ur_rtde receive + control interfaces to ``host``. Not thread-safe (nor is ur_rtde's)."""

    def __init__(self, host: str, *, frequency_hz: float, connect_timeout_s: float, liveness_timeout_s: float,
                 remote_control_check: bool = True):
        """``remote_control_check``: ur_rtde's check that the pendant is in Remote Control. Keep it on
        for real robots (a robot in Local mode then fails here with ur_rtde's "enable remote control");
        only the assembly turns it off, for fake controllers on 127.0.0.N (the check needs a real
        pendant's dashboard)."""
        self.host = host
        self.liveness = Liveness(liveness_timeout_s)
        self.lost = ""  # why the link was declared lost; "" while usable
        # ur_rtde's control interface is not thread-safe: calls are serialised, so that stop()
        # from another thread reaches the controller between two calls of the control thread.
        self._call_lock = threading.RLock()
        self.recv = self.ctrl = None
        self.io_thread_ids: list[int] = []
        probe_controller(host, connect_timeout_s)
        import rtde_control  # late: the driver module imports without ur_rtde installed
        import rtde_receive

        what = f"UR controller {host}:"
        threads_before = _thread_ids()
        self.recv = call_with_deadline(
            lambda: rtde_receive.RTDEReceiveInterface(host, frequency_hz, RECEIVE_VARIABLES),
            connect_timeout_s, f"{what} RTDEReceiveInterface()")
        flags = FLAG_UPLOAD_SCRIPT | (0 if remote_control_check else FLAG_DISABLE_REMOTE_CONTROL_CHECK)
        try:
            self.ctrl = call_with_deadline(
                lambda: rtde_control.RTDEControlInterface(host, frequency_hz, flags),
                connect_timeout_s, f"{what} RTDEControlInterface()")
        except RuntimeError as e:
            self.recv = None  # just connected and healthy: its destructor returns promptly
            if "remote control" in str(e).lower():
                raise DeviceError(f"{what} the robot is in Local mode ({e}): switch the teach pendant to "
                                  "Remote Control (PolyScope: the mode icon, top right; enable it once under "
                                  "Settings > System > Remote Control)") from e
            raise
        except Exception:
            self.recv = None
            raise
        # ur_rtde's receive threads (one per interface), for callers that set their priority.
        self.io_thread_ids = sorted(_thread_ids() - threads_before)
        # The pendant may hold a TCP offset; the cell's poses are tool0's, so make the TCP the flange.
        self.call(self.ctrl.setTcp, [0.0] * 6)

    # -- reading ---------------------------------------------------------------------------
    def read(self) -> URState:
        """The latest state (does not judge it; see ``alive``)."""
        r = self.recv
        now = time.monotonic_ns()
        state = URState(now, r.getTimestamp(), np.array(r.getActualQ()), np.array(r.getActualQd()),
                        np.array(r.getTargetQ()), tuple(r.getActualTCPPose()), r.getRobotMode(),
                        r.getSafetyMode(), r.getRuntimeState(), np.array(r.getActualTCPForce()[:3], float))
        self.liveness.observe(state.controller_time_s, now)
        return state

    def call(self, method, *args):
        """A control-interface call. ur_rtde raises RuntimeError both when it finds the link
        dead (then LinkLost) and when the controller refuses something (then DeviceError)."""
        if self.lost:
            raise LinkLost(self.lost)
        try:
            with self._call_lock:
                return method(*args)
        except RuntimeError as e:
            if self.connected():
                raise DeviceError(f"UR controller {self.host}: {method.__name__}() failed: {e}") from e
            self.lost = (f"UR controller {self.host}: RTDE link dropped during {method.__name__}() ({e}); "
                         "the controller's watchdog stops the arm; call reconnect()")
            raise LinkLost(self.lost) from e

    def connected(self) -> bool:
        return bool(self.recv is not None and self.ctrl is not None and self.recv.isConnected()
                    and self.ctrl.isConnected())

    def check_alive(self, state: URState) -> None:
        """Raise LinkLost when a socket is down or the timestamp stopped advancing."""
        if self.lost:
            raise LinkLost(self.lost)
        if not self.connected():
            self.lost = (f"UR controller {self.host}: RTDE link dropped (isConnected() is false); "
                         "the controller's watchdog stops the arm; call reconnect()")
        elif self.liveness.is_stale(state.t_ns):
            self.lost = (f"UR controller {self.host}: RTDE link stalled, controller time stuck at "
                         f"{state.controller_time_s:.3f} s for {self.liveness.stale_s(state.t_ns) * 1e3:.0f} ms; "
                         "the controller's watchdog stops the arm; call reconnect()")
        if self.lost:
            raise LinkLost(self.lost)

    def check_motion_allowed(self, state: URState) -> None:
        """Raise LinkLost, SafetyStop (protective / emergency stop) or ScriptStopped."""
        self.check_alive(state)
        if not state.safety.can_move:
            raise SafetyStop(f"UR controller {self.host}: safety mode {mode_name(SafetyMode, state.safety_mode)}; "
                             f"the arm is stopped. {OPERATOR_HINT.get(state.safety, '')}")
        if not state.program_running:
            raise ScriptStopped(f"UR controller {self.host}: the RTDE control script is not running "
                                f"(runtime state {mode_name(RuntimeState, state.runtime_state)}: watchdog, stop "
                                "or script error); it is re-uploaded before the next command")

    def explain_refusal(self, call: str, within_s: float = 0.05) -> None:
        """A ur_rtde call returned False: raise why. The receive stream can lag the control
        interface's own state by a controller tick or more, so look again for ``within_s``."""
        deadline = time.monotonic() + within_s
        while True:
            self.check_motion_allowed(self.read())  # raises the specific reason when there is one
            if time.monotonic() > deadline:
                break
            time.sleep(0.001)
        raise ScriptStopped(f"UR controller {self.host}: {call} was refused by the control script while "
                            "the link, safety and program looked healthy; see the controller log")

    def checked_state(self) -> URState:
        """One reading judged alive. Staleness counts from the last *observed* change, so after
        any pause a live link shows a new timestamp at once and a dead one is stale at once."""
        state = self.read()
        self.check_alive(state)
        return state

    # -- teardown ----------------------------------------------------------------------------
    def close(self, *, release_timeout_s: float) -> None:
        """Stop the script when the link is healthy, then release both interfaces."""
        if self.ctrl is not None and not self.lost and self.connected():
            try:
                self.ctrl.stopScript()
            except RuntimeError:
                pass
        if self.lost and not self._released(release_timeout_s):
            _ABANDONED.extend(i for i in (self.ctrl, self.recv) if i is not None)
        # Dropping the last reference runs each destructor: disconnect(), join, a 0.5 s pause.
        self.ctrl = self.recv = None

    def _released(self, timeout_s: float) -> bool:
        """After a loss: wait until ur_rtde let go of both sockets, or the link came back.

        Either way the receive threads can then be joined; a thread still blocked in a
        read on a silent socket (ur_rtde's deadline is 2.5 s) cannot.
        """
        deadline = time.monotonic() + timeout_s
        lost_at = self.liveness.last_value
        while time.monotonic() < deadline:
            down = [i is None or not i.isConnected() for i in (self.ctrl, self.recv)]
            if all(down):
                return True
            if not down[1] and self.recv.getTimestamp() != lost_at and self.ctrl.isConnected():
                return True  # data flows again (a stall ended): a normal teardown works
            time.sleep(0.01)
        return False
