"""The UR5's stop() goes straight to the controller while a move or a stream runs in another
thread, and the RTDE watchdog guards blocking moves as well as streams."""

import threading
import time
import types

import numpy as np
import pytest

import drivers.ur5.rtde as rtde_module
from core.errors import SafetyStop
from drivers.ur5 import LinkLost
from drivers.ur5.link import ScriptStopped
from tests.panda_helpers import InThread
from tests.ur5_support import connected_arm, fake_controller, ur5_config

HOST = "127.0.0.42"
STOPJ, SERVO_STOP = "34", "16"


@pytest.fixture(scope="module")
def fake():
    with fake_controller(HOST) as f:
        yield f


@pytest.fixture
def arm(fake, sim_config):
    arm = connected_arm(ur5_config(sim_config, HOST))
    yield arm
    arm.close()


def test_stop_during_a_blocking_move_stops_it_at_once(arm, fake):
    q0 = arm.joint_state().q
    target = q0 + np.array([1.0, 0, 0, 0, 0, 0])
    move = InThread(arm.move_joints, target, speed_scale=0.1, timeout_s=20.0)
    fake.wait_for(lambda s: abs(s["q"][0] - q0[0]) > 0.02, 5.0, "the move under way")
    stops = fake.state()["commands"].get(STOPJ, 0)
    t_stop = time.monotonic()
    arm.stop()
    with pytest.raises(SafetyStop, match="interrupted by stop"):
        move.result(5.0)
    assert move.ended_at - t_stop < 1.0  # not the move's 20 s timeout
    state = fake.wait_for(lambda s: s["motion"] == "idle", 2.0, "the arm at rest")
    assert state["commands"].get(STOPJ, 0) == stops + 1
    assert 0.02 < abs(state["q"][0] - q0[0]) < 0.9  # stopped on the way


def test_stop_during_a_servo_stream_reaches_the_controller_at_once(arm, fake):
    stream = arm.servo_stream()
    stream.set_target(stream.q_cmd + np.array([0.6, 0, 0, 0, 0, 0]))
    stopped = threading.Event()
    errors = []

    def control_loop():
        ctrl = stream.link.ctrl
        try:
            while True:
                t0 = ctrl.initPeriod()
                stream.step()
                ctrl.waitPeriod(t0)
        except (SafetyStop, LinkLost, ScriptStopped) as e:
            errors.append(e)

    loop = threading.Thread(target=control_loop, daemon=True)
    loop.start()
    fake.wait_for(lambda s: s["motion"] != "idle", 5.0, "the stream moving the arm")
    stops = fake.state()["commands"].get(SERVO_STOP, 0)
    arm.stop()
    stopped.set()
    loop.join(2.0)
    assert not loop.is_alive() and errors and "stream was stopped" in str(errors[0])
    state = fake.wait_for(lambda s: s["commands"].get(SERVO_STOP, 0) == stops + 1, 1.0, "servoStop at the controller")
    fake.wait_for(lambda s: s["motion"] == "idle", 2.0, "the arm at rest")
    assert abs(state["q"][0] - stream.q_cmd[0]) < 0.6


def test_the_watchdog_stops_a_blocking_move_when_the_client_stalls(arm, fake, monkeypatch):
    """The client freezes for longer than the watchdog's period mid-move: the controller stops."""
    stalled = []

    def sleep(s):
        if not stalled and fake.state()["motion"] != "idle":
            stalled.append(time.monotonic())
            time.sleep(4.0 / arm.config.watchdog_min_frequency_hz)  # four watchdog periods, no kick
        time.sleep(s)

    monkeypatch.setattr(rtde_module, "time", types.SimpleNamespace(monotonic=time.monotonic, sleep=sleep))
    q0 = arm.joint_state().q
    trips = fake.state()["counters"]["watchdog_trips"]
    with pytest.raises(ScriptStopped):
        arm.move_joints(q0 + np.array([1.0, 0, 0, 0, 0, 0]), speed_scale=0.1, timeout_s=20.0)
    assert stalled
    state = fake.wait_for(lambda s: s["motion"] == "idle", 2.0, "the arm braked by the watchdog")
    assert state["counters"]["watchdog_trips"] == trips + 1 and state["runtime_state"] == 1  # program stopped
    assert abs(state["q"][0] - q0[0]) < 0.9
