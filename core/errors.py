"""One error hierarchy for the whole cell.

Messages say what failed, with which value, and what to do about it, so that an
operator reading a held cell's reason can act on it without the source.
"""


class CellError(Exception):
    """Base of every error the cell raises on purpose."""


class ConfigError(CellError):
    """A configuration file or value is wrong; the message names the field."""


class DeviceError(CellError):
    """A device failed, disconnected or answered nonsense."""


class DeviceNotConnectedError(DeviceError):
    """A device method was called before ``connect()`` or after ``close()``."""


class DeviceAlreadyConnectedError(DeviceError):
    """``connect()`` was called on a device that is already connected."""


class DeviceTimeout(DeviceError):
    """A blocking device call did not finish within its timeout."""


class SafetyStop(CellError):
    """A command was refused or stopped because it would break a safety limit."""


class PerceptionError(CellError):
    """Perception input is unusable (too few points, NaN, degenerate geometry)."""


class SceneError(CellError):
    """The simulated world could not be built as asked (e.g. clutter does not fit)."""


class PlanningError(CellError):
    """No safe motion could be planned (IK failed, path blocked, bad planner input)."""


class LimitViolation(SafetyStop):
    """A command refused (or a motion stopped) by a safety limit: ``quantity`` names what was
    measured (e.g. ``fingertips.z_m``, ``dq[2]``, ``collision``), ``value`` what it was, ``limit``
    the bound it broke. Lives here, below controller and drivers, because both the supervisor's
    envelope and the Panda bridge's own envelope raise it."""

    def __init__(self, message: str, *, quantity: str, value, limit):
        super().__init__(message)
        self.quantity, self.value, self.limit = quantity, value, limit
