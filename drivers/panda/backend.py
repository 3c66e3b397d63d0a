"""What the Panda bridge core needs from a robot backend (libfranka or simulated).

A backend owns the robot connection and the control loop that steps its
``JointMotionGenerator`` (``self.motion``) every control cycle; the bridge core
(``drivers/panda/bridge.py``) owns Zenoh, requests, replies and timeouts. The core
calls the methods below from its own threads, so backends guard their state.
"""

from abc import ABC, abstractmethod

from drivers.panda.messages import PandaState
from drivers.panda.motion import JointMotionGenerator
from planning.trajectories import MotionLimits


class Unsupported(RuntimeError):
    """The backend does not offer this (camera without --camera, faults on hardware)."""


class PandaBackend(ABC):
    """One Panda: state, motion through ``self.motion``, recovery and the Franka Hand.

    ``limits``: the arm's joint motion limits (rad, rad/s, ...), for the generator;
    ``servo_timeout_s``: a servo stream pausing longer is braked to rest.
    """

    name = "backend"

    def __init__(self, limits: MotionLimits, *, servo_timeout_s: float):
        self.limits, self.servo_timeout_s = limits, servo_timeout_s
        self.motion: JointMotionGenerator | None = None

    @abstractmethod
    def start(self) -> None:
        """Connect, create ``self.motion`` at the measured position, start the control loop."""

    @abstractmethod
    def close(self) -> None:
        """Brake any motion, end the control loop and disconnect (bounded time)."""

    @abstractmethod
    def state(self) -> PandaState:
        """The newest state (``seq`` is set by the core)."""

    @abstractmethod
    def motion_blocker(self) -> str | None:
        """Why the arm cannot take a motion command now (reflex, user stop...), or None."""

    @abstractmethod
    def recover(self, timeout_s: float) -> None:
        """Clear a reflex (libfranka automatic error recovery); DeviceError if it cannot."""

    @abstractmethod
    def gripper(self, request: dict) -> dict:
        """Run one Franka Hand action (COMMAND_FIELDS['gripper']); reply fields."""

    def capture(self, timeout_s: float) -> bytes:
        """One RGB-D frame as a CAPTURE_ENCODING payload."""
        raise Unsupported(f"the {self.name} backend serves no camera")

    def inject_fault(self, fault: str) -> dict:
        """Fault injection (sim only)."""
        raise Unsupported(f"the {self.name} backend takes no injected faults")
