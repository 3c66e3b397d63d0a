"""A fake Robotiq gripper: a Modbus RTU peer on a pty that the real driver talks to."""

from core.exports import lazy_exports

_EXPORTS = {
    "FakeRobotiq": "robotiq",
    "world_touch_probe": "robotiq",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
