"""Frame sources: the one small contract every camera backend implements.

A source is what actually produces frames: a live device (run inside the camera
process, see ``drivers.camera.process``), a recording, an MKV or bag file, or a test fake.
A source object is created unopened in the supervisor, may be pickled to another
process, and is opened there. :class:`SourceCamera` turns a source into an
``RGBDCamera`` in the current process (used for replays).
"""

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from config.schema import Intrinsics
from core.errors import DeviceError, DeviceTimeout
from drivers.camera.health import CameraHealthMonitor, HealthLimits, check_frame
from drivers.interfaces import Health, RGBDCamera, RGBDFrame


class EndOfStream(DeviceError):
    """A replayed recording has no more frames."""


@dataclass(frozen=True)
class SourceInfo:
    """What a source says once open.

    ``intrinsics`` describe the registered frames it delivers; ``depth_scale`` is raw
    units per metre; ``live`` sources (real cameras) are read continuously and serve
    the newest frame, the others (replays) serve every frame in order on request;
    ``fps`` is the nominal rate (Hz).
    """

    intrinsics: Intrinsics
    depth_scale: float
    device: str
    serial: str = ""
    live: bool = True
    fps: float | None = None


@dataclass(frozen=True)
class SourceFrame:
    """One registered frame: ``t_ns`` capture time, colour (H,W,3) uint8 RGB, depth (H,W) uint16
    raw, and the flange pose ``T_base_flange`` (4x4, arm base frame) recorded with it, if any.

    Live sources stamp ``t_ns`` with ``time.monotonic_ns()`` when the frame arrives;
    replays return the recorded time."""

    t_ns: int
    colour: np.ndarray
    depth: np.ndarray
    T_base_flange: np.ndarray | None = None


class FrameSource(Protocol):
    def open(self) -> SourceInfo:
        """Open the device or file; raise DeviceError / ConfigError naming the fix."""

    def read(self, timeout_s: float) -> SourceFrame:
        """The next frame; DeviceTimeout when none comes within ``timeout_s``, EndOfStream at the end."""

    def close(self) -> None:
        """Release everything; safe after a failed open."""


class SourceCamera(RGBDCamera):
    """An RGBDCamera over a frame source read in this process (replays, offline tools).

    ``last_flange_pose`` is the recorded flange pose of the last captured frame, if any.
    """

    def __init__(self, source: FrameSource, name: str = "camera", limits: HealthLimits | None = None):
        super().__init__(name)
        self.source = source
        self._limits = limits
        self.info: SourceInfo | None = None
        self.monitor = CameraHealthMonitor(limits)
        self.last_flange_pose: np.ndarray | None = None

    def _connect(self) -> None:
        try:
            self.info = self.source.open()
        except BaseException:
            self.source.close()
            raise
        if self._limits is None:
            self.monitor.limits = HealthLimits(expected_fps=self.info.fps)

    def _close(self) -> None:
        self.source.close()

    def _health(self) -> Health:
        return self.monitor.health()

    def intrinsics(self) -> Intrinsics:
        self.require_connected()
        return self.info.intrinsics

    def capture(self, *, timeout_s: float = 1.0) -> RGBDFrame:
        self.require_connected()
        try:
            frame = self.source.read(timeout_s)
        except DeviceTimeout:
            self.monitor.timeout()
            raise
        except EndOfStream:
            raise
        except DeviceError:
            self.monitor.error()
            raise
        check_frame(self.info.intrinsics, frame.colour, frame.depth, f"{self.name} ({self.info.device})")
        self.monitor.frame(frame.t_ns, frame.depth)
        self.last_flange_pose = frame.T_base_flange
        return RGBDFrame(frame.t_ns, frame.colour, frame.depth, self.info.depth_scale)
