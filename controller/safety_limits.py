"""The arms' safety limits: defined in ``config/safety_limits.py`` (below the drivers, so the
Panda bridge reads the same numbers); re-exported here for the supervisor's code."""

from config.safety_limits import BoxSpec, SafetyLimits, panda_safety_limits, ur5_safety_limits

__all__ = ["BoxSpec", "SafetyLimits", "panda_safety_limits", "ur5_safety_limits"]
