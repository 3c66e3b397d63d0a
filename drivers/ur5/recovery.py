"""Bring a stopped UR controller back to a running control script, within a deadline.

Steps, each only when needed: unlock a protective stop through the dashboard (PolyScope
refuses for 5 s after the stop, so it is retried), power on and release the brakes
after an emergency stop was released, then ``reuploadScript()`` and wait for the
program to play. An emergency stop still pressed, a safeguard stop or a fault is
never cleared from here: those need a person at the cell.
"""

import time

from core.errors import DeviceError, DeviceTimeout, SafetyStop
from drivers.interfaces import SafetyState
from drivers.ur5.codes import OPERATOR_HINT, RobotMode, SafetyMode, mode_name
from drivers.ur5.deadline import call_with_deadline
from drivers.ur5.link import Link, ScriptStopped, URState

RETRY_S = 0.25  # between dashboard unlock attempts and mode polls


def recover_controller(link: Link, state: URState, timeout_s: float, *, operator: bool) -> None:
    """Raise SafetyStop when a person must act, DeviceTimeout when a step does not finish in time.

    ``operator``: the operator allowed it, so the dashboard steps (unlock, power on, brake
    release) may run; without it only a re-upload of the script is done.
    """
    deadline = time.monotonic() + timeout_s
    if state.safety == SafetyState.PROTECTIVE_STOP and not operator:
        raise SafetyStop(f"UR controller {link.host}: protective stop; {OPERATOR_HINT[SafetyState.PROTECTIVE_STOP]}")
    if state.safety not in (SafetyState.NORMAL, SafetyState.REDUCED, SafetyState.PROTECTIVE_STOP):
        raise SafetyStop(f"UR controller {link.host}: safety mode {mode_name(SafetyMode, state.safety_mode)} cannot "
                         f"be cleared remotely; {OPERATOR_HINT.get(state.safety, 'see the teach pendant')}")
    needs_dashboard = state.safety == SafetyState.PROTECTIVE_STOP or state.robot_mode != RobotMode.RUNNING
    if needs_dashboard and not operator:
        raise SafetyStop(f"UR controller {link.host}: robot mode {mode_name(RobotMode, state.robot_mode)}; powering "
                         "on and releasing the brakes needs the operator: recover(operator_ack=True)")
    if needs_dashboard:
        _dashboard_steps(link, state, deadline)
    state = _wait(link, lambda s: s.safety.can_move and s.robot_mode == RobotMode.RUNNING, deadline,
                  "the robot running in normal safety mode")
    if not state.program_running:
        _reupload(link)
        # both interfaces must see it: each has its own state stream, and either can lag
        _wait(link, lambda s: s.program_running and link.call(link.ctrl.isProgramRunning), deadline,
              "the re-uploaded control script to play")


def _reupload(link: Link) -> None:
    """reuploadScript(), once more if it lost a race: it stops a program it still believes
    running, and the dashboard answers "Failed to execute: stop" when that program just ended."""
    for attempt in (1, 2):
        try:
            if link.call(link.ctrl.reuploadScript):
                return
        except DeviceError:
            if attempt == 2 or link.checked_state().program_running:
                raise
    raise ScriptStopped(f"UR controller {link.host}: reuploadScript() failed; check the script port 30003")


def _dashboard_steps(link: Link, state: URState, deadline: float) -> None:
    import dashboard_client  # late: the driver module imports without ur_rtde installed

    dash = dashboard_client.DashboardClient(link.host)
    call_with_deadline(lambda: dash.connect(2000), max(deadline - time.monotonic(), 0.5),
                       f"UR dashboard {link.host}:29999 connect()")
    try:
        if state.safety == SafetyState.PROTECTIVE_STOP:
            _unlock(link, dash, deadline)
        if state.robot_mode in (RobotMode.POWER_OFF, RobotMode.POWER_ON, RobotMode.IDLE):
            dash.powerOn()
            _wait(link, lambda s: s.robot_mode in (RobotMode.IDLE, RobotMode.RUNNING), deadline, "power on")
            dash.brakeRelease()
    finally:
        dash.disconnect()


def _unlock(link: Link, dash, deadline: float) -> None:
    while True:
        try:
            dash.unlockProtectiveStop()  # raises while PolyScope still refuses (5 s rule)
            dash.closeSafetyPopup()
            return
        except RuntimeError as e:
            if time.monotonic() + RETRY_S > deadline:
                raise DeviceTimeout(f"UR controller {link.host}: protective stop could not be unlocked before the "
                                    f"recovery deadline ({e}); unlock it on the teach pendant") from e
        time.sleep(RETRY_S)


def _wait(link: Link, condition, deadline: float, what: str) -> URState:
    while True:
        state = link.read()
        link.check_alive(state)
        if condition(state):
            return state
        if time.monotonic() > deadline:
            raise DeviceTimeout(f"UR controller {link.host}: waited in vain for {what} (robot mode "
                                f"{mode_name(RobotMode, state.robot_mode)}, safety mode "
                                f"{mode_name(SafetyMode, state.safety_mode)})")
        time.sleep(0.005)
