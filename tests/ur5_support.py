"""Shared pieces of the UR5 tests: a fake controller per module and a config pointing at it.

Every module uses its own loopback address (127.0.0.N), so modules can run in parallel;
The fakes have no pendant, so their configs set ``remote_control_check: False`` (ur_rtde then
passes FLAG_DISABLE_REMOTE_CONTROL_CHECK); the driver keeps the check on by default.
"""

import time
from contextlib import contextmanager

from drivers.ur5 import UR5RTDEArm
from sim_fakes.ur5 import FakeURProcess

# Short enough for tests, long enough for a loaded 2-core machine. Watchdog and liveness are slower
# than the cell's (10 Hz, 50 ms): tests run without real-time scheduling next to other work, where a
# 100 ms scheduling gap is no fault.
TEST_UR5 = {"connect_timeout_s": 2.0, "reconnect_backoff_s": 0.05, "recovery_timeout_s": 5.0,
            "link_release_timeout_s": 4.0, "watchdog_min_frequency_hz": 4.0, "liveness_timeout_s": 0.2,
            "remote_control_check": False}


def ur5_config(sim_config, host: str, **overrides):
    return sim_config.ur5.model_copy(update=dict(TEST_UR5, host=host, **overrides))


@contextmanager
def fake_controller(host: str, **kwargs):
    fake = FakeURProcess(host, lifetime_s=150, **kwargs).start()
    try:
        yield fake
    finally:
        fake.stop()


def connected_arm(config) -> UR5RTDEArm:
    arm = UR5RTDEArm(config)
    arm.connect()
    return arm


def elapsed_s(t0: float) -> float:
    return time.monotonic() - t0


def wait_until(condition, timeout_s: float, what: str) -> None:
    """Poll ``condition()`` against a deadline (the RTDE stream shows a change a tick later)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not seen within {timeout_s} s")
        time.sleep(0.002)  # pacing the poll, not a synchronisation


def stream_until(stream, cycles: int, on_cycle=None):
    """Step a servo stream with ur_rtde's pacing; ``on_cycle(n)`` runs after cycle n's step.

    Returns (cycles run, the exception that ended the stream or None, monotonic time of it).
    """
    ctrl = stream.link.ctrl
    for n in range(1, cycles + 1):
        t0 = ctrl.initPeriod()
        try:
            step = stream.step()
        except Exception as e:  # the point of the fault tests: which error, how fast
            return n, e, time.monotonic()
        if on_cycle is not None:
            on_cycle(n)
        ctrl.waitPeriod(t0)
        if step.finished:
            return n, None, time.monotonic()
    return cycles, None, time.monotonic()
