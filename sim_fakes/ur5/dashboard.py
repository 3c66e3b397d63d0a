"""Dashboard server (port 29999) answers: one request line in, one reply line out.

Replies follow PolyScope 5's wording where ur_rtde's ``DashboardClient`` checks it
(``Stopped``, ``Protective stop releasing``, a version matching ``\\d+.\\d+.\\d+.\\d+``).
"""

from sim_fakes.ur5.state import (IDLE, PLAYING, POWER_OFF, RUNNING, FakeURController)

WELCOME = "Connected: Universal Robots Dashboard Server"
SERIAL_NUMBER = "20185500001"
ROBOT_MODES = {POWER_OFF: "POWER_OFF", IDLE: "IDLE", RUNNING: "RUNNING", 4: "POWER_ON"}
SAFETY_MODES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY", 5: "SAFEGUARD_STOP",
                6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT"}


def answer(c: FakeURController, line: str) -> str:
    """The reply to one dashboard request (without the newline)."""
    request = line.strip()
    key = request.lower()
    for prefix, handler in _PREFIXED:
        if key.startswith(prefix):
            return handler(c, request[len(prefix):].strip())
    handler = _EXACT.get(key)
    return handler(c) if handler else f"could not understand: '{request}'"


def _polyscope(c: FakeURController) -> str:
    return "URSoftware {}.{}.{}.{} (Dec 06 2021)".format(*c.version)


def _stop(c: FakeURController) -> str:
    if c.runtime_state != PLAYING:
        return "Failed to execute: stop"
    c.end_program("stopped from the dashboard")
    return "Stopped"


def _unlock(c: FakeURController) -> str:
    return c.unlock_protective_stop()[1]


def _power_on(c: FakeURController) -> str:
    c.power(True)
    return "Powering on"


def _power_off(c: FakeURController) -> str:
    c.power(False)
    return "Powering off"


def _brake_release(c: FakeURController) -> str:
    c.brake_release()
    return "Brake releasing"


def _program_state(c: FakeURController) -> str:
    state = "PLAYING" if c.runtime_state == PLAYING else "STOPPED"
    return f"{state} {c.program_name or '<unnamed>'}"


_EXACT = {
    "polyscopeversion": _polyscope,
    "get serial number": lambda c: SERIAL_NUMBER,
    "is in remote control": lambda c: "true" if c.remote_control else "false",
    "get robot model": lambda c: c.arm.robot_model,
    "robotmode": lambda c: f"Robotmode: {ROBOT_MODES.get(c.robot_mode, 'RUNNING')}",
    "safetymode": lambda c: f"Safetymode: {SAFETY_MODES.get(c.safety_mode, 'FAULT')}",
    "safetystatus": lambda c: f"Safetystatus: {SAFETY_MODES.get(c.safety_mode, 'FAULT')}",
    "programstate": _program_state,
    "running": lambda c: f"Program running: {'true' if c.runtime_state == PLAYING else 'false'}",
    "stop": _stop,
    "play": lambda c: "Failed to execute: play",
    "pause": lambda c: "Failed to execute: pause",
    "unlock protective stop": _unlock,
    "close safety popup": lambda c: "closing safety popup",
    "close popup": lambda c: "closing popup",
    "power on": _power_on,
    "power off": _power_off,
    "brake release": _brake_release,
    "restart safety": lambda c: "Restarting safety",
    "get loaded program": lambda c: f"Loaded program: {c.program_name or '<none>'}",
    "isprogramsaved": lambda c: "true",
    "shutdown": lambda c: "Shutting down",
    "quit": lambda c: "Disconnected",
}
_PREFIXED = [
    ("addtolog", lambda c, rest: "Added log message"),
    ("popup", lambda c, rest: "showing popup"),
    ("load ", lambda c, rest: f"File not found: {rest}"),
    ("setuserrole", lambda c, rest: "Setting user role"),
]
