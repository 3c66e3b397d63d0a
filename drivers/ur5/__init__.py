"""The UR5 through ur_rtde: the arm driver, its servo stream, guarded moves, link watch and recovery."""

from core.exports import lazy_exports

_EXPORTS = {
    "SafetyMode": "codes",
    "safety_state_of": "codes",
    "call_with_deadline": "deadline",
    "ContactSample": "guarded",
    "GuardedMove": "guarded",
    "plan_line": "guarded",
    "LinkLost": "link",
    "UR5RTDEArm": "rtde",
    "GuardedMoveResult": "guarded",
    "ServoStep": "stream",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
