"""Waiting on a streaming tactile sensor's frames in tests, without sleeps."""

import time


def frame_until(sensor, predicate, timeout_s: float = 2.0):
    """The first new frame (newest at each wake-up) that satisfies ``predicate``: robust to reader lag."""
    seq, deadline = sensor.latest().seq, time.monotonic() + timeout_s
    while True:
        frame = sensor.reader.wait_frame(seq, max(0.0, deadline - time.monotonic()))
        assert frame is not None, "no frame satisfied the condition in time"
        if predicate(frame):
            return frame
        seq = frame.seq


def frame_after(sensor, frames: int = 3):
    """A frame at least ``frames`` newer than the current one."""
    return sensor.reader.wait_frame(sensor.latest().seq + frames, timeout_s=2.0)
