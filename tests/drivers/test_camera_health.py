"""Camera health: depth checks, frame-rate monitoring, timeouts and frame-size checks."""

import numpy as np
import pytest

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.camera import CameraHealthMonitor, FrameRateMeter, HealthLimits, check_frame, depth_problem

GOOD = np.full((4, 5), 800, np.uint16)
PERIOD_30HZ = 33_333_333


def test_depth_problems():
    assert depth_problem(np.zeros((4, 5), np.uint16)) == "zero"
    assert depth_problem(np.full((4, 5), 65535, np.uint16)) == "saturated"
    mostly_fine = GOOD.copy()
    mostly_fine[:1] = 65535  # 25 % saturated: a bright patch, not a saturated frame
    assert depth_problem(mostly_fine) is None and depth_problem(GOOD) is None


def test_frame_rate_meter():
    meter = FrameRateMeter(window=5)
    assert meter.fps() is None
    for i in range(8):
        meter.add(i * PERIOD_30HZ)
    assert meter.fps() == pytest.approx(30.0)


def test_bad_depth_in_a_row_makes_the_camera_unhealthy_until_a_good_frame():
    mon = CameraHealthMonitor(HealthLimits(bad_frame_limit=3))
    for i in range(3):
        assert mon.frame(i * PERIOD_30HZ, np.zeros((4, 5), np.uint16)) == "zero"
    health = mon.health()
    assert not health.ok and health.state == "degraded" and "3 zero depth frames in a row" in health.detail
    assert health.counters["zero_depth"] == 3
    mon.frame(4 * PERIOD_30HZ, GOOD)
    assert mon.health().ok and mon.health().counters["zero_depth"] == 3


def test_low_frame_rate_is_reported_with_the_fix():
    mon = CameraHealthMonitor(HealthLimits(expected_fps=30.0))
    for i in range(12):
        mon.frame(i * 100_000_000, GOOD)  # 10 Hz
    health = mon.health()
    assert not health.ok and "frame rate 10.0 Hz is below 50% of the configured 30 Hz" in health.detail
    assert "USB 3" in health.detail


def test_the_sources_own_rate_wins_over_delivered_frames():
    mon = CameraHealthMonitor(HealthLimits(expected_fps=30.0))
    for i in range(12):
        mon.frame(i * 500_000_000, GOOD, source_fps=29.9)  # polled slowly, device at full rate
    assert mon.health().ok and mon.measured_fps == 29.9


def test_timeouts_in_a_row():
    mon = CameraHealthMonitor(HealthLimits(timeout_limit=2))
    assert mon.timeout() == 1 and mon.health().ok
    assert mon.timeout() == 2
    assert not mon.health().ok and mon.health().counters["timeouts"] == 2
    mon.frame(0, GOOD)
    assert mon.health().ok


INTR = Intrinsics(width=5, height=4, fx=4.0, fy=4.0, cx=2.0, cy=2.0)


def test_check_frame():
    colour = np.zeros((4, 5, 3), np.uint8)
    check_frame(INTR, colour, GOOD, "cam")
    with pytest.raises(ConfigError, match="frames are 6x4 but camera.intrinsics says 5x4"):
        check_frame(INTR, np.zeros((4, 6, 3), np.uint8), np.zeros((4, 6), np.uint16), "cam")
    with pytest.raises(DeviceError, match="not registered"):
        check_frame(INTR, np.zeros((8, 10, 3), np.uint8), GOOD, "cam")
    with pytest.raises(DeviceError, match="uint16"):
        check_frame(INTR, colour, GOOD.astype(np.float32), "cam")
    with pytest.raises(DeviceError, match="RGB"):
        check_frame(INTR, np.zeros((4, 5, 4), np.uint8), GOOD, "cam")
