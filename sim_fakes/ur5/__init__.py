"""A fake UR controller process that the unmodified ur_rtde client accepts: RTDE wire, dashboard, the
control script's registers, motion, and the mirror of its joints into the simulated world.
"""

from core.exports import lazy_exports

_EXPORTS = {
    "answer": "dashboard",
    "MotionFault": "motion",
    "UR5Motion": "motion",
    "FakeURProcess": "process",
    "Cmd": "script",
    "ControlScript": "script",
    "DONE": "script",
    "READY": "script",
    "Registers": "script",
    "TactileContact": "world_mirror",
    "mirror_joints": "world_mirror",
    "world_contact": "world_mirror",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
