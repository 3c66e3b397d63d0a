"""Real ur_rtde against the fake controller process: connect, moves, servo streaming."""

import dataclasses
import time

import numpy as np
import pytest

from core.errors import DeviceTimeout, SafetyStop
from core.transforms import make_T
from drivers.ur5.codes import RuntimeState
from tests.ur5_support import connected_arm, fake_controller, stream_until, ur5_config

HOST = "127.0.0.2"
SERVOJ, MOVEJ, MOVEL = "11", "1", "3"


@pytest.fixture(scope="module")
def fake():
    with fake_controller(HOST) as f:
        yield f


@pytest.fixture(scope="module")
def arm(fake, sim_config):
    arm = connected_arm(ur5_config(sim_config, HOST))
    yield arm
    arm.close()


def test_connect_reads_the_controller_state(arm, fake):
    health = arm.health()
    assert health.ok and health.state == "normal", health
    state = fake.state()
    js = arm.joint_state()
    assert np.allclose(js.q, state["q"], atol=1e-9) and js.dq.shape == (6,)
    # The pose RTDE streams (rotation vector) matches the cell's own kinematics of tool0.
    assert np.allclose(arm.tool_pose().T_base_tool, arm.model.fk(js.q), atol=1e-9)


def test_move_joints_arrives_and_reports_rest(arm, fake):
    before = fake.state()["commands"].get(MOVEJ, 0)
    target = arm.joint_state().q + np.array([0.2, -0.1, 0.1, 0.0, 0.1, 0.2])
    js = arm.move_joints(target, speed_scale=1.0, timeout_s=5.0)
    assert np.max(np.abs(js.q - target)) < 2e-3 and np.max(np.abs(js.dq)) < 2e-3
    assert fake.state()["commands"][MOVEJ] == before + 1


def test_linear_move_reaches_the_pose(arm, fake):
    T = arm.tool_pose().T_base_tool
    goal = make_T(T[:3, :3], T[:3, 3] + [0.03, -0.02, -0.04])
    arm.move_pose(goal, linear=True, speed_scale=1.0, timeout_s=5.0)
    assert np.linalg.norm(arm.tool_pose().T_base_tool[:3, 3] - goal[:3, 3]) < 5e-4
    assert fake.state()["commands"].get(MOVEL, 0) >= 1


def test_unreachable_pose_is_refused_before_anything_is_sent(arm, fake):
    before = dict(fake.state()["commands"])
    far = make_T(np.eye(3), [2.0, 0.0, 0.3])
    with pytest.raises(SafetyStop, match="out of reach"):
        arm.move_pose(far)
    assert fake.state()["commands"] == before


def test_move_that_overruns_its_timeout_is_stopped(arm, fake):
    q0 = arm.joint_state().q
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="did not finish within 0.1 s"):
        arm.move_joints(q0 + np.array([1.0, 0, 0, 0, 0, 0]), speed_scale=0.2, timeout_s=0.1)
    assert time.monotonic() - t0 < 2.0  # timeout + a stopJ, not ur_rtde's own 300 s wait
    state = fake.wait_for(lambda s: s["motion"] == "idle", 2.0, "the arm at rest after the stop")
    assert 0.001 < abs(state["q"][0] - q0[0]) < 0.9  # stopped on the way, not at the target


def test_servo_stream_follows_ruckig_to_the_target(arm, fake):
    stream = arm.servo_stream()
    assert fake.state()["watchdog_hz"] == pytest.approx(arm.config.watchdog_min_frequency_hz)
    before = fake.state()["commands"].get(SERVOJ, 0)
    target = stream.q_cmd + np.array([0.15, 0.0, -0.1, 0.0, 0.0, 0.2])
    stream.set_target(target)
    cycles, error, _ = stream_until(stream, 2000)
    assert error is None and cycles < 2000
    final = stream.finish()
    assert np.max(np.abs(final.q - target)) < 1e-3
    # one servoJ per cycle reached the script (the controller ticks at the same 500 Hz)
    assert fake.state()["commands"][SERVOJ] - before >= 0.8 * (cycles + 1)


def test_servo_step_beyond_the_velocity_limit_is_refused(arm):
    q = arm.joint_state().q
    with pytest.raises(SafetyStop, match="over its velocity limit"):
        arm.servo_joints(q + np.array([0.05, 0, 0, 0, 0, 0]))
    arm.stop()


def test_idle_watchdog_stop_is_reuploaded_before_the_next_move(arm, fake):
    stream = arm.servo_stream()  # arms the watchdog; idle afterwards lets it trip
    stream.finish()
    fake.wait_for(lambda s: s["runtime_state"] == 1, 2.0, "the watchdog stopping the idle program")
    uploads = arm.counters["script_uploads"]
    arm.move_joints(arm.joint_state().q + 0.01, speed_scale=1.0, timeout_s=5.0)
    assert arm.counters["script_uploads"] == uploads + 1


def test_a_watchdog_stop_the_receive_stream_has_not_shown_yet_is_reuploaded(arm, fake, monkeypatch):
    # CI (loaded host): the fake had stopped the program, the receive stream still said running,
    # so the move skipped the re-upload and its setWatchdog() was refused.
    stream = arm.servo_stream()
    stream.finish()
    fake.wait_for(lambda s: s["runtime_state"] == 1, 2.0, "the watchdog stopping the idle program")
    target = arm.joint_state().q + 0.01
    read, stale = arm.link.read, [True]

    def lagging_read():
        state = read()
        if stale.pop() if stale else False:  # the first reading still shows the program running
            return dataclasses.replace(state, runtime_state=RuntimeState.PLAYING)
        return state
    monkeypatch.setattr(arm.link, "read", lagging_read)
    uploads = arm.counters["script_uploads"]
    arm.move_joints(target, speed_scale=1.0, timeout_s=5.0)
    assert not stale and arm.counters["script_uploads"] == uploads + 1
