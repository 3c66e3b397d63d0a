"""The bridge's libfranka backend: the real Panda through pylibfranka 0.21 (optional extra).

Written against pylibfranka 0.21's API (``Robot(ip, RealtimeConfig)``, ``read_once()``,
``start_joint_position_control(ControllerMode)`` -> ``readOnce()`` / ``writeOnce()``,
``automatic_error_recovery()``, ``Gripper``). The tests and ``cell bench franka_loop``
run it against a stand-in of those bindings with a simulated 1 kHz controller
(``sim_fakes/panda/pylibfranka_standin.py``), handed in as ``module=``; the real
module is imported only when none is given.

One control thread owns the Robot: idle, it reads the state (``read_once``, ~1 kHz);
while the motion generator has a motion, it runs a joint-position control session at
1 kHz and writes one setpoint per cycle. libfranka allows ~0.5 ms of work per cycle
before it reports ``communication_constraints_violation``: the cycle does one
generator tick and no conversion (the publisher converts the newest state). A
``ControlException`` (reflex) halts the generator; ``recover`` runs
``automatic_error_recovery`` in the control thread, between reads. If this process
dies, the robot's controller stops the arm as soon as setpoints stop arriving
(communication reflex) - the safe state of a vanished bridge.
"""

import logging
import queue
import threading
import time

import numpy as np

from core.errors import DeviceError, DeviceTimeout
from drivers.panda.backend import PandaBackend
from drivers.panda.libfranka_state import state_from_robot_state
from drivers.panda.messages import PandaState
from drivers.panda.motion import JointMotionGenerator
from planning.trajectories import MotionLimits

log = logging.getLogger("panda_libfranka")
CONTROL_DT = 0.001  # the Franka control interface runs at 1 kHz
MOVING_PHASES = ("moving", "servo", "stopping")
BLOCKING_MODES = {0: "robot mode 'other' (brakes closed or Desk in control?)", 3: "the arm is being hand-guided",
                  4: "the arm is in reflex; send recover", 5: "the user stop is pressed; release it, then recover",
                  6: "automatic error recovery is running"}
INSTALL_HINT = ("the libfranka backend needs pylibfranka 0.21 (pip install 'pylibfranka==0.21.*' on the Panda's "
                "real-time host, with libfranka's system libraries); without a robot use --backend sim")


def import_pylibfranka():
    """The pylibfranka module, or DeviceError saying how to get it (imported lazily)."""
    try:
        import pylibfranka
    except ImportError as exc:
        raise DeviceError(INSTALL_HINT) from exc
    return pylibfranka


class LibfrankaBackend(PandaBackend):
    """The Panda at ``robot_ip``; ``realtime=False`` selects RealtimeConfig.kIgnore."""

    name = "libfranka"

    def __init__(self, robot_ip: str, limits: MotionLimits, *, servo_timeout_s: float, realtime: bool = True,
                 use_gripper: bool = True, module=None):
        """``module``: the pylibfranka bindings to use (default: import the installed ones)."""
        super().__init__(limits, servo_timeout_s=servo_timeout_s)
        self.robot_ip, self.realtime, self.use_gripper = robot_ip, realtime, use_gripper
        self._module = module
        self._fr = self.robot = self.hand = None
        self._rs, self._rs_t_ns = None, 0
        self._gripper = (float("nan"), False)
        self._jobs: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle --------------------------------------------------------------------
    def start(self) -> None:
        fr = self._fr = self._module or import_pylibfranka()
        rt = fr.RealtimeConfig.kEnforce if self.realtime else fr.RealtimeConfig.kIgnore
        try:
            self.robot = fr.Robot(self.robot_ip, rt)
            rs = self.robot.read_once()
        except fr.NetworkException as exc:
            raise DeviceError(f"cannot reach the Panda at {self.robot_ip}: {exc}; check the cable, the IP and "
                              "that FCI is activated in Desk") from exc
        except RuntimeError as exc:  # RealtimeException and friends derive from RuntimeError
            raise DeviceError(f"libfranka refused to start on {self.robot_ip}: {exc}; on a kernel without "
                              "PREEMPT_RT run with --no-realtime (bench use only)") from exc
        self._store(rs)
        self.motion = JointMotionGenerator(self.limits, np.array(rs.q), dt=CONTROL_DT,
                                           servo_timeout_s=self.servo_timeout_s)
        if self.use_gripper:
            self._open_gripper(fr)
        self._thread = threading.Thread(target=self._loop, name="libfranka-control", daemon=True)
        self._thread.start()

    def _open_gripper(self, fr) -> None:
        try:
            self.hand = fr.Gripper(self.robot_ip)
            gs = self.hand.read_once()
            self._gripper = (float(gs.width), bool(gs.is_grasped))
        except RuntimeError as exc:
            log.warning("no Franka Hand at %s (%s): gripper commands will fail", self.robot_ip, exc)
            self.hand = None

    def close(self) -> None:
        if self.motion is not None:
            self.motion.stop("stopped", "the bridge is shutting down").wait(2.0)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.robot = self.hand = None  # pybind destructors close the connections

    # -- control thread -------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._run_jobs()
                if self.motion.phase in MOVING_PHASES:
                    self._control_session()
                else:
                    rs = self.robot.read_once()
                    self._store(rs)
                    self.motion.track(rs.q)
            except self._fr.NetworkException as exc:
                log.error("lost the Panda: %s", exc)
                self.motion.halt(f"network: {exc}")
                self._stop.wait(0.1)  # read_once fails at once without a link: do not spin

    def _control_session(self) -> None:
        fr = self._fr
        try:
            ctrl = self.robot.start_joint_position_control(fr.ControllerMode.JointImpedance)
            while True:
                rs, period = ctrl.readOnce()
                self._rs = rs  # converted by the publisher thread, not here (cycle budget)
                q, _ = self.motion.tick(period.to_sec())
                command = fr.JointPositions(q.tolist())
                if self.motion.phase == "idle" or self._stop.is_set():
                    command.motion_finished = True
                    ctrl.writeOnce(command)
                    return
                ctrl.writeOnce(command)
        except fr.ControlException as exc:  # a reflex: libfranka has already stopped the arm
            log.error("control exception: %s", exc)
            rs = self.robot.read_once()
            self._store(rs)
            self.motion.halt(f"libfranka reflex: {exc}; errors: {rs.last_motion_errors}", rs.q)

    def _store(self, rs) -> None:
        self._rs, self._rs_t_ns = rs, time.monotonic_ns()

    def _run_jobs(self) -> None:
        while True:
            try:
                fn, done = self._jobs.get_nowait()
            except queue.Empty:
                return
            try:
                done["result"] = fn()
            except Exception as exc:  # handed to the waiting command thread
                done["error"] = exc
            done["event"].set()

    def _in_control_thread(self, fn, timeout_s: float):
        done = {"event": threading.Event()}
        self._jobs.put((fn, done))
        if not done["event"].wait(timeout_s):
            raise DeviceTimeout(f"the libfranka control thread did not run the request within {timeout_s} s")
        if "error" in done:
            raise DeviceError(f"libfranka: {done['error']}") from done["error"]
        return done.get("result")

    # -- backend interface ----------------------------------------------------------------
    def state(self) -> PandaState:
        width, grasped = self._gripper
        return state_from_robot_state(self._rs, t_ns=self._rs_t_ns or time.monotonic_ns(),
                                      motion_code=self.motion.phase_code, gripper_width_m=width,
                                      gripper_grasped=grasped)

    def motion_blocker(self) -> str | None:
        rs = self._rs
        mode = int(rs.robot_mode)
        if mode in BLOCKING_MODES:
            return BLOCKING_MODES[mode]
        if bool(rs.current_errors):
            return f"errors active: {rs.current_errors}; send recover"
        if self.motion.phase == "halted":
            return "the last motion faulted; send recover"
        return None

    def recover(self, timeout_s: float) -> None:
        def recover_now():
            self.robot.automatic_error_recovery()
            rs = self.robot.read_once()
            self._store(rs)
            self.motion.release(rs.q)
        self._in_control_thread(recover_now, timeout_s)

    def gripper(self, request: dict) -> dict:
        if self.hand is None:
            raise DeviceError(f"no Franka Hand answered at {self.robot_ip}")
        action, timeout_s = request["action"], request["timeout_s"]
        calls = {
            "home": lambda: self.hand.homing(),
            "move": lambda: self.hand.move(request["width_m"], request["speed_m_s"]),
            "grasp": lambda: self.hand.grasp(request["width_m"], request["speed_m_s"], request["force_n"],
                                             request["epsilon_m"], request["epsilon_m"]),
            "stop": lambda: self.hand.stop(),
        }
        if action not in calls:
            raise DeviceError(f"gripper action {action!r} is unknown; use {sorted(calls)}")
        ok = _call_with_timeout(calls[action], timeout_s, on_timeout=self.hand.stop)
        gs = self.hand.read_once()
        self._gripper = (float(gs.width), bool(gs.is_grasped))
        if not ok and action != "grasp":  # a failed grasp is an answer (nothing held), not a fault
            raise DeviceError(f"gripper {action} failed at width {gs.width:.4f} m")
        return {"width_m": float(gs.width), "grasped": bool(gs.is_grasped)}


def _call_with_timeout(fn, timeout_s: float, *, on_timeout):
    """Run a blocking libfranka gripper call; on timeout stop the jaws and raise."""
    result: dict = {}

    def target():
        try:
            result["value"] = fn()
        except Exception as exc:
            result["error"] = exc

    worker = threading.Thread(target=target, daemon=True, name="franka-hand")
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        on_timeout()
        raise DeviceTimeout(f"the Franka Hand did not finish within {timeout_s} s; it was told to stop")
    if "error" in result:
        raise DeviceError(f"Franka Hand: {result['error']}") from result["error"]
    return result["value"]
