"""Small typed contracts every device implements, real or simulated.

Every reading carries ``t_ns`` from ``time.monotonic_ns()`` (simulated devices
use their simulated clock in the same unit). Connection state is enforced here,
once, so that drivers only implement the ``_connect``/``_close`` hooks.
"""

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum, IntEnum

import numpy as np

from config.hand_geometry import TaxelLayout
from config.schema import Intrinsics
from core.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError


@dataclass(frozen=True)
class Health:
    """What a device says about itself; ``counters`` hold dropped/corrupt/late frames etc."""

    ok: bool
    state: str
    detail: str = ""
    counters: dict[str, int] = field(default_factory=dict)


class Device(ABC):
    """connect / close / health and a context manager, with connection state checked once."""

    def __init__(self, name: str):
        self.name = name
        self._connected = False

    @property
    def connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        if self._connected:
            raise DeviceAlreadyConnectedError(f"{self.name} is already connected; close() it first")
        self._connect()
        self._connected = True

    def close(self) -> None:
        """Release the device; safe to call twice."""
        if self._connected:
            self._connected = False
            self._close()

    def reconnect(self) -> None:
        """Reopen after a fault whose cause was fixed: close, then connect (drivers override this
        where they have a better way, e.g. restarting their stream)."""
        self.close()
        self.connect()

    def health(self) -> Health:
        if not self._connected:
            return Health(ok=False, state="disconnected", detail=f"{self.name} is not connected")
        return self._health()

    def require_connected(self) -> None:
        if not self._connected:
            raise DeviceNotConnectedError(f"{self.name} is not connected; call connect() first")

    def __enter__(self):
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @abstractmethod
    def _connect(self) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...

    def _health(self) -> Health:
        return Health(ok=True, state="connected")


# --- arms ---------------------------------------------------------------------------


class SafetyState(Enum):
    """The arm's safety state, in the cell's words (UR safety_mode / Franka robot mode)."""

    NORMAL = "normal"
    REDUCED = "reduced"
    PROTECTIVE_STOP = "protective_stop"
    SAFEGUARD_STOP = "safeguard_stop"
    EMERGENCY_STOP = "emergency_stop"
    FAULT = "fault"
    DISCONNECTED = "disconnected"

    @property
    def can_move(self) -> bool:
        return self in (SafetyState.NORMAL, SafetyState.REDUCED)


@dataclass(frozen=True)
class JointState:
    """Joint positions (rad) and velocities (rad/s) at ``t_ns``."""

    t_ns: int
    q: np.ndarray
    dq: np.ndarray


@dataclass(frozen=True)
class ToolPose:
    """Pose of the tool flange in the arm's base frame at ``t_ns``."""

    t_ns: int
    T_base_tool: np.ndarray


class Arm(Device):
    """A joint-space robot arm. Poses are in the arm's base frame."""

    n_dof: int

    @abstractmethod
    def joint_state(self) -> JointState: ...

    @abstractmethod
    def tool_pose(self) -> ToolPose: ...

    @abstractmethod
    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        """Move to joint positions (rad) and block until there or ``timeout_s``."""

    @abstractmethod
    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        """Move the flange to a pose (straight line if ``linear``), blocking."""

    @abstractmethod
    def servo_joints(self, q) -> None:
        """Stream one joint setpoint (rad); the caller keeps the rate."""

    @abstractmethod
    def stop(self) -> None:
        """Decelerate to standstill now."""

    @abstractmethod
    def safety_state(self) -> SafetyState: ...

    def external_force(self) -> np.ndarray | None:
        """The external force on the tool the arm measures (N, base frame; a controller's estimate,
        offset included), or None where the arm has no such reading."""
        return None


# --- gripper ------------------------------------------------------------------------


class ObjectDetection(IntEnum):
    """Robotiq gOBJ semantics: what stopped the fingers."""

    MOVING = 0
    CONTACT_OPENING = 1
    CONTACT_CLOSING = 2
    AT_POSITION = 3


@dataclass(frozen=True)
class GripperStatus:
    """Jaw opening (m), motor current (A), object detection and fault at ``t_ns``."""

    t_ns: int
    activated: bool
    width_m: float
    object_detection: ObjectDetection
    fault_code: int = 0
    fault_text: str = ""
    current_a: float = 0.0

    @property
    def object_detected(self) -> bool:
        return self.object_detection in (ObjectDetection.CONTACT_OPENING, ObjectDetection.CONTACT_CLOSING)


class Gripper(Device):
    """A parallel-jaw gripper."""

    stroke_m: float

    @abstractmethod
    def activate(self, *, timeout_s: float = 5.0) -> GripperStatus: ...

    @abstractmethod
    def move(self, width_m: float, speed_m_s: float, force_n: float, *, wait: bool = True,
             timeout_s: float = 5.0) -> GripperStatus:
        """Move the jaws to an opening (m) with speed (m/s) and grip force (N)."""

    @abstractmethod
    def status(self) -> GripperStatus: ...


# --- tactile ------------------------------------------------------------------------


@dataclass(frozen=True)
class TactileFrame:
    """One sample of a tactile array.

    ``forces`` (N,3) in newtons, per taxel, in the finger frame; ``normalised``
    (N,) is 1.0 at rest and reaches ``tau_f`` (1.1) at contact.
    """

    t_ns: int
    sensor: str
    seq: int
    forces: np.ndarray
    normalised: np.ndarray


class TactileSensor(Device):
    """A taxel array on one finger."""

    layout: TaxelLayout

    @abstractmethod
    def start(self) -> None: ...

    @abstractmethod
    def stop(self) -> None: ...

    @abstractmethod
    def bias(self, *, samples: int = 100, timeout_s: float = 2.0) -> None:
        """Take the current (unloaded) reading as the baseline."""

    @abstractmethod
    def latest(self, max_age_s: float | None = None) -> TactileFrame:
        """Newest frame; raises DeviceTimeout when older than ``max_age_s``."""


# --- camera -------------------------------------------------------------------------


@dataclass(frozen=True)
class RGBDFrame:
    """Colour (H,W,3) uint8 RGB and depth (H,W) uint16 raw (metres = raw / depth_scale)."""

    t_ns: int
    colour: np.ndarray
    depth: np.ndarray
    depth_scale: float

    def depth_m(self) -> np.ndarray:
        return self.depth.astype(np.float64) / self.depth_scale


class RGBDCamera(Device):
    """A depth camera with colour registered to depth."""

    @abstractmethod
    def intrinsics(self) -> Intrinsics: ...

    @abstractmethod
    def capture(self, *, timeout_s: float = 1.0) -> RGBDFrame: ...
