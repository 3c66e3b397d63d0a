"""Camera health: frame checks, frame-rate monitoring and the counters ``health()`` shows.

A frame is *bad* when its depth is all zero (no return at all: lens covered, laser
off, a stream that delivers empty images after an unplug) or mostly saturated
(every pixel at the raw maximum, 65535). Single bad frames happen; the camera is
reported unhealthy only after ``bad_frame_limit`` of them in a row, or when the
measured frame rate falls below ``min_fps_fraction`` of the configured one.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.interfaces import Health

SATURATED_RAW = 65535  # uint16 maximum: the raw value a saturated depth pixel reads
SATURATED_SHARE = 0.5  # a frame with more than this share of saturated pixels is "saturated"


def depth_problem(depth: np.ndarray) -> str | None:
    """``"zero"`` for an all-zero depth image, ``"saturated"`` for a mostly saturated one, else None."""
    if not depth.any():
        return "zero"
    if np.count_nonzero(depth == SATURATED_RAW) > SATURATED_SHARE * depth.size:
        return "saturated"
    return None


def check_frame(intrinsics: Intrinsics, colour: np.ndarray, depth: np.ndarray, where: str) -> None:
    """Refuse a frame whose type or size does not fit the camera's intrinsics.

    Raises ConfigError when depth is not ``intrinsics.height x width`` (the config or
    the camera mode is wrong) and DeviceError when the images themselves are malformed.
    """
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise DeviceError(f"{where}: depth must be (H,W) uint16, got {depth.shape} {depth.dtype}")
    if colour.dtype != np.uint8 or colour.ndim != 3 or colour.shape[2] != 3:
        raise DeviceError(f"{where}: colour must be (H,W,3) uint8 RGB, got {colour.shape} {colour.dtype}")
    h, w = depth.shape
    if (w, h) != (intrinsics.width, intrinsics.height):
        raise ConfigError(
            f"{where}: frames are {w}x{h} but camera.intrinsics says {intrinsics.width}x{intrinsics.height}; "
            f"set camera.intrinsics (width, height, fx, fy, cx, cy) for this mode, or choose the "
            f"depth_mode / colour_resolution / align_depth_to_colour that gives "
            f"{intrinsics.width}x{intrinsics.height}")
    if colour.shape[:2] != depth.shape:
        raise DeviceError(f"{where}: colour {colour.shape[1]}x{colour.shape[0]} is not registered to depth {w}x{h}; "
                          "set camera.align_depth_to_colour so that both come out in one camera's geometry")


class FrameRateMeter:
    """Frame rate (Hz) over the last ``window`` capture timestamps (ns)."""

    def __init__(self, window: int = 30):
        self._stamps: deque[int] = deque(maxlen=window)

    def add(self, t_ns: int) -> None:
        self._stamps.append(int(t_ns))

    def fps(self) -> float | None:
        """None until two frames with distinct timestamps were seen."""
        if len(self._stamps) < 2 or self._stamps[-1] <= self._stamps[0]:
            return None
        return (len(self._stamps) - 1) * 1e9 / (self._stamps[-1] - self._stamps[0])


@dataclass
class HealthLimits:
    """When a camera stops being healthy (see the module docstring)."""

    expected_fps: float | None = None
    min_fps_fraction: float = 0.5
    bad_frame_limit: int = 3
    timeout_limit: int = 3
    min_frames_for_fps: int = 10


class CameraHealthMonitor:
    """Counts what happens to a camera's frames and turns it into a ``Health``.

    Counters: frames, timeouts, errors, zero_depth, saturated_depth, and whatever
    the owner adds with :meth:`count` (process_deaths, restarts, ...).
    """

    def __init__(self, limits: HealthLimits | None = None):
        self.limits = limits or HealthLimits()
        self.counters: dict[str, int] = {"frames": 0, "timeouts": 0, "errors": 0,
                                         "zero_depth": 0, "saturated_depth": 0}
        self._meter = FrameRateMeter()
        self._source_fps: float | None = None
        self._bad_in_row = 0
        self._timeouts_in_row = 0
        self.last_problem: str | None = None

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n

    def frame(self, t_ns: int, depth: np.ndarray, source_fps: float | None = None) -> str | None:
        """Record one delivered frame; returns its depth problem, if any.

        ``source_fps`` is the rate the source itself measured (a live camera read
        continuously); without it the rate is measured on delivered frames.
        """
        self.count("frames")
        self._timeouts_in_row = 0
        self._meter.add(t_ns)
        self._source_fps = source_fps
        problem = depth_problem(depth)
        if problem:
            self.count(f"{problem}_depth")
            self._bad_in_row += 1
        else:
            self._bad_in_row = 0
        self.last_problem = problem
        return problem

    def timeout(self) -> int:
        """Record a frame timeout; returns how many came in a row."""
        self.count("timeouts")
        self._timeouts_in_row += 1
        return self._timeouts_in_row

    def error(self) -> None:
        self.count("errors")

    @property
    def measured_fps(self) -> float | None:
        return self._source_fps if self._source_fps is not None else self._meter.fps()

    def problems(self) -> list[str]:
        """Why the camera is not healthy now (empty: healthy)."""
        lim, out = self.limits, []
        if self._bad_in_row >= lim.bad_frame_limit:
            out.append(f"{self._bad_in_row} {self.last_problem} depth frames in a row: check the lens, "
                       "the distance to the scene and the cable")
        if self._timeouts_in_row >= lim.timeout_limit:
            out.append(f"{self._timeouts_in_row} frame timeouts in a row")
        fps = self.measured_fps
        if (lim.expected_fps and fps is not None and self.counters["frames"] >= lim.min_frames_for_fps
                and fps < lim.min_fps_fraction * lim.expected_fps):
            out.append(f"frame rate {fps:.1f} Hz is below {lim.min_fps_fraction:.0%} of the configured "
                       f"{lim.expected_fps:g} Hz: use a USB 3 port and a shorter cable")
        return out

    def health(self, state: str = "streaming", extra: list[str] | None = None) -> Health:
        """``extra``: problems the owner knows of (e.g. a dead camera process)."""
        problems = list(extra or []) + self.problems()
        fps = self.measured_fps
        rate = f"{fps:.1f} Hz" if fps is not None else "rate not measured yet"
        detail = "; ".join(problems) if problems else f"{self.counters['frames']} frames, {rate}"
        if problems and state == "streaming":
            state = "degraded"
        return Health(ok=not problems, state=state, detail=detail,
                      counters=dict(self.counters))
