"""UR controller state codes as RTDE reports them, and what they mean for the cell.

Pure data: ``robot_mode``, ``safety_mode``, ``runtime_state`` and the
``safety_status_bits`` layout (UR RTDE guide), with the cell's ``SafetyState``
for each safety mode and an operator hint per stop.
"""

from enum import IntEnum

from drivers.interfaces import SafetyState


class RobotMode(IntEnum):
    NO_CONTROLLER = -1
    DISCONNECTED = 0
    CONFIRM_SAFETY = 1
    BOOTING = 2
    POWER_OFF = 3
    POWER_ON = 4
    IDLE = 5
    BACKDRIVE = 6
    RUNNING = 7
    UPDATING_FIRMWARE = 8


class SafetyMode(IntEnum):
    NORMAL = 1
    REDUCED = 2
    PROTECTIVE_STOP = 3
    RECOVERY = 4
    SAFEGUARD_STOP = 5
    SYSTEM_EMERGENCY_STOP = 6
    ROBOT_EMERGENCY_STOP = 7
    VIOLATION = 8
    FAULT = 9
    VALIDATE_JOINT_ID = 10
    UNDEFINED_SAFETY_MODE = 11
    AUTOMATIC_MODE_SAFEGUARD_STOP = 12
    SYSTEM_THREE_POSITION_ENABLING_STOP = 13


class RuntimeState(IntEnum):
    STOPPING = 0
    STOPPED = 1
    PLAYING = 2
    PAUSING = 3
    PAUSED = 4
    RESUMING = 5


class SafetyStatusBit(IntEnum):
    """Bit numbers of ``safety_status_bits``."""

    IS_NORMAL_MODE = 0
    IS_REDUCED_MODE = 1
    IS_PROTECTIVE_STOPPED = 2
    IS_RECOVERY_MODE = 3
    IS_SAFEGUARD_STOPPED = 4
    IS_SYSTEM_EMERGENCY_STOPPED = 5
    IS_ROBOT_EMERGENCY_STOPPED = 6
    IS_EMERGENCY_STOPPED = 7
    IS_VIOLATION = 8
    IS_FAULT = 9
    IS_STOPPED_DUE_TO_SAFETY = 10


SAFETY_STATE = {
    SafetyMode.NORMAL: SafetyState.NORMAL,
    SafetyMode.REDUCED: SafetyState.REDUCED,
    SafetyMode.PROTECTIVE_STOP: SafetyState.PROTECTIVE_STOP,
    SafetyMode.RECOVERY: SafetyState.FAULT,
    SafetyMode.SAFEGUARD_STOP: SafetyState.SAFEGUARD_STOP,
    SafetyMode.AUTOMATIC_MODE_SAFEGUARD_STOP: SafetyState.SAFEGUARD_STOP,
    SafetyMode.SYSTEM_THREE_POSITION_ENABLING_STOP: SafetyState.SAFEGUARD_STOP,
    SafetyMode.SYSTEM_EMERGENCY_STOP: SafetyState.EMERGENCY_STOP,
    SafetyMode.ROBOT_EMERGENCY_STOP: SafetyState.EMERGENCY_STOP,
    SafetyMode.VIOLATION: SafetyState.FAULT,
    SafetyMode.FAULT: SafetyState.FAULT,
}

# What the operator must do, per cell safety state (used in error messages).
OPERATOR_HINT = {
    SafetyState.PROTECTIVE_STOP: "inspect the cell, then recover (unlock protective stop + re-upload the script)",
    SafetyState.SAFEGUARD_STOP: "close the safeguard / reset the safety input, then recover",
    SafetyState.EMERGENCY_STOP: "release the emergency stop, power on and release brakes, then recover",
    SafetyState.FAULT: "read the fault on the teach pendant, restart safety, then recover",
    SafetyState.DISCONNECTED: "check the controller and its network link, then reconnect",
}


def safety_state_of(safety_mode: int) -> SafetyState:
    """The cell's SafetyState for a UR ``safety_mode`` code (unknown codes are faults)."""
    try:
        return SAFETY_STATE.get(SafetyMode(safety_mode), SafetyState.FAULT)
    except ValueError:
        return SafetyState.FAULT


def mode_name(enum: type[IntEnum], code: int) -> str:
    """``NAME(code)`` for messages, tolerant of codes the table does not know."""
    try:
        return f"{enum(code).name}({code})"
    except ValueError:
        return f"UNKNOWN({code})"
