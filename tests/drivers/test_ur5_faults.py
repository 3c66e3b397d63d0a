"""Faults injected into the fake controller while real ur_rtde streams to it: each ends in a
defined safe state with a clear error within a bounded time (docs/ur5.md)."""

import time

import numpy as np
import pytest

from core.errors import DeviceError, SafetyStop
from drivers.interfaces import SafetyState
from drivers.ur5 import LinkLost
from tests.ur5_support import connected_arm, fake_controller, stream_until, ur5_config, wait_until

HOST = "127.0.0.4"
STOPPED = 1  # runtime_state


@pytest.fixture(scope="module")
def fake():
    with fake_controller(HOST) as f:
        yield f


@pytest.fixture(scope="module")
def arm(fake, sim_config):
    arm = connected_arm(ur5_config(sim_config, HOST, reconnect_retries=2))
    yield arm
    arm.close()


def stream_with_fault(arm, fake, fault: str, at_cycle: int = 40):
    """Servo towards a far target and inject ``fault`` mid-motion; return (error, seconds to it)."""
    stream = arm.servo_stream()
    stream.set_target(stream.q_cmd + np.array([0.4, 0, 0, 0, 0, 0]))
    injected = []

    def inject(n):
        if n == at_cycle:
            fake.command(fault)
            injected.append(time.monotonic())
    _, error, t_error = stream_until(stream, 1500, inject)
    assert injected, "the stream ended before the fault was injected"
    return error, t_error - injected[0]


def test_link_dropped_during_servo_is_detected_then_reconnected(arm, fake):
    error, after_s = stream_with_fault(arm, fake, "drop 0.3")
    assert isinstance(error, LinkLost) and "dropped" in str(error), error
    assert after_s < 0.25  # typically < 1 ms: the reset socket is seen at once
    assert arm.safety_state() is SafetyState.DISCONNECTED
    # the controller's RTDE watchdog (10 Hz) stops the program and the arm, with no client
    fake.wait_for(lambda s: s["runtime_state"] == STOPPED and s["motion"] == "idle", 1.0,
                  "the watchdog stopping the arm")
    arm.reconnect()  # refused while the drop lasts, then accepted: bounded retries
    assert arm.health().ok
    arm.move_joints(arm.joint_state().q - np.array([0.05, 0, 0, 0, 0, 0]), speed_scale=1.0, timeout_s=5.0)


def test_stalled_link_is_detected_by_the_frozen_timestamp(arm, fake):
    error, after_s = stream_with_fault(arm, fake, "stall 0.4")
    assert isinstance(error, LinkLost) and "stalled" in str(error), error
    assert after_s < arm.config.liveness_timeout_s + 0.1
    fake.wait_for(lambda s: s["runtime_state"] == STOPPED and s["motion"] == "idle", 1.0,
                  "the watchdog stopping the arm")
    arm.reconnect()  # waits until the stall ends and ur_rtde's threads can be joined
    arm.move_joints(arm.joint_state().q + np.array([0.05, 0, 0, 0, 0, 0]), speed_scale=1.0, timeout_s=5.0)


def test_emergency_stop_needs_a_person_then_recovers(arm, fake):
    fake.command("estop")
    with pytest.raises(SafetyStop, match="EMERGENCY"):
        arm.move_joints(arm.joint_state().q + 0.01)
    with pytest.raises(SafetyStop, match="release the emergency stop"):
        arm.recover(operator_ack=True)
    fake.command("estop_release")
    wait_until(lambda: arm.safety_state() is not SafetyState.EMERGENCY_STOP, 1.0, "the released emergency stop")
    with pytest.raises(SafetyStop, match="recover"):
        arm.move_joints(arm.joint_state().q + 0.01)  # powered off: never powered on without the operator
    arm.recover(operator_ack=True)  # power on, brake release, re-upload
    assert arm.safety_state() is SafetyState.NORMAL
    arm.move_joints(arm.joint_state().q - 0.01, speed_scale=1.0, timeout_s=5.0)


def test_reconnect_gives_up_after_bounded_retries(arm, fake):
    fake.command("drop 30")  # the controller stays away
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match="failed after 2 attempts"):
        arm.reconnect()
    assert time.monotonic() - t0 < 10.0
    assert arm.safety_state() is SafetyState.DISCONNECTED
    with pytest.raises(LinkLost):
        arm.joint_state()
