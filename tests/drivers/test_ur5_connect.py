"""Connecting to controllers that are not there or do not answer: a clear error, in bounded time,
and no interface left behind."""

import signal
import time

import pytest

from core.errors import DeviceError, DeviceTimeout
from drivers.interfaces import SafetyState
from drivers.ur5 import UR5RTDEArm, call_with_deadline
from tests.ur5_support import fake_controller, ur5_config

NOBODY = "127.0.0.5"  # nothing listens here
SILENT = "127.0.0.6"  # a fake that accepts connections and never answers


@pytest.fixture(scope="module")
def silent():
    with fake_controller(SILENT, mute=True) as f:
        yield f


def test_unreachable_controller_fails_at_once(sim_config):
    arm = UR5RTDEArm(ur5_config(sim_config, NOBODY))
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match="nothing listens on port 29999"):
        arm.connect()
    assert time.monotonic() - t0 < 1.0
    assert not arm.connected and arm.safety_state() is SafetyState.DISCONNECTED


def test_controller_that_never_answers_hits_the_connect_deadline(sim_config, silent):
    arm = UR5RTDEArm(ur5_config(sim_config, SILENT, connect_timeout_s=0.5))
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="accepted but sent no"):
        arm.connect()
    assert time.monotonic() - t0 < 1.5
    assert not arm.connected and arm.link is None


def test_deadline_interrupts_a_hung_ur_rtde_constructor(silent):
    """Without the probe: ur_rtde's own constructor blocks on the silent socket, holding the GIL."""
    import rtde_receive

    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="did not finish within 0.5 s"):
        call_with_deadline(lambda: rtde_receive.RTDEReceiveInterface(SILENT, 500.0, ["timestamp"]), 0.5,
                           "RTDEReceiveInterface()")
    assert time.monotonic() - t0 < 1.5


def test_deadline_gives_back_the_previous_alarm():
    fired = []
    previous = signal.signal(signal.SIGALRM, lambda *_: fired.append(1))
    signal.setitimer(signal.ITIMER_REAL, 30.0)
    try:
        assert call_with_deadline(lambda: 42, 1.0, "a quick call") == 42
        remaining, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 25.0 < remaining <= 30.0
        assert not fired and signal.getsignal(signal.SIGALRM) is not previous
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
