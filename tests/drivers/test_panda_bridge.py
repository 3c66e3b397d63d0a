"""The Panda bridge process (sim backend) and the Zenoh client, over real sessions on loopback.

One bridge process serves the whole module; each test leaves the arm idle and NORMAL.
"""

import json

import numpy as np
import pytest
import zenoh

from bench.zenoh_rtt import measure_state_rtt
from core.errors import DeviceError, DeviceTimeout, SafetyStop
from drivers.interfaces import SafetyState
from drivers.panda import command_key, encode_request, supervisor_key
from drivers.zenoh_config import peer_config
from planning.kinematics import load_panda
from sim_fakes.world import PANDA_HOME
from tests.panda_helpers import InThread, bridge_and_client


@pytest.fixture(scope="module")
def link(sim_config, tmp_path_factory):
    with bridge_and_client(sim_config, tmp_path_factory.mktemp("bridge"), extra_args=("--camera",)) as (bridge, client):
        yield bridge, client


@pytest.fixture
def panda(link):
    """The client, with the arm idle at a known pose after each test."""
    _, client = link
    yield client
    if client.bridge_alive and client.safety_state() is not SafetyState.NORMAL:
        client.recover()
    client.move_joints(PANDA_HOME, speed_scale=1.0, timeout_s=10.0)


def _nudged(q, joint=0, by=0.2):
    q = np.array(q, float)
    q[joint] += by
    return q


def test_state_streams_at_the_configured_rate_with_every_field(panda, sim_config):
    first = panda.state()
    # Over a second: a few-ms stall of a loaded host is a small share of it.
    last = panda.wait_for_state(lambda s: s.seq >= first.seq + 200, timeout_s=5.0)
    rate = (last.seq - first.seq) / ((last.t_ns - first.t_ns) / 1e9)
    assert rate >= 100 and rate == pytest.approx(sim_config.panda.state_rate_hz, rel=0.1)
    np.testing.assert_allclose(last.T_base_flange, load_panda().fk(last.q), atol=1e-9)
    assert last.q.shape == last.dq.shape == (7,) and last.wrench_ext.shape == (6,)
    assert last.mode_name == "idle" and last.errors == 0 and panda.safety_state() is SafetyState.NORMAL
    np.testing.assert_array_equal(panda.joint_state().q, panda.state().q)
    assert panda.health().ok and panda.health().counters["states"] > 200


def test_move_joints_reaches_the_target(panda):
    target = _nudged(panda.joint_state().q, 0, 0.3)
    reached = panda.move_joints(target, speed_scale=0.8, timeout_s=5.0)
    np.testing.assert_allclose(reached.q, target, atol=1e-9)
    state = panda.wait_for_state(lambda s: s.motion_name == "idle" and np.allclose(s.q, target, atol=1e-6), 1.0)
    assert not state.dq.any()


@pytest.mark.parametrize("linear", [False, True])
def test_move_pose_puts_the_flange_on_the_pose(panda, linear):
    T = panda.tool_pose().T_base_tool.copy()
    T[:3, 3] += [0.03, -0.02, -0.04]
    panda.move_pose(T, linear=linear, speed_scale=0.8, timeout_s=5.0)
    state = panda.wait_for_state(lambda s: s.motion_name == "idle", 1.0)
    assert np.linalg.norm(state.T_base_flange[:3, 3] - T[:3, 3]) < 1e-3
    assert np.allclose(state.T_base_flange[:3, :3], T[:3, :3], atol=1e-3)


def test_servo_stream_is_followed_and_a_pause_brakes_the_arm(panda):
    q0 = panda.joint_state().q
    seq = panda.state().seq
    for k in range(1, 41):  # one setpoint per published state: paced by the bridge, not by sleeps
        panda.servo_joints(_nudged(q0, 1, 0.002 * k))
        seq = panda.wait_for_state(lambda s, n=seq: s.seq > n, 1.0).seq
    assert panda.state().motion_name == "servo"
    state = panda.wait_for_state(lambda s: s.motion_name == "idle", 2.0)  # stream paused > servo_timeout_s
    assert state.q[1] == pytest.approx(q0[1] + 0.08, abs=0.01)


def test_stop_mid_move_brakes_to_rest_and_the_move_reports_it(panda):
    target = _nudged(panda.joint_state().q, 0, 1.5)
    move = InThread(panda.move_joints, target, speed_scale=0.2, timeout_s=10.0)
    panda.wait_for_state(lambda s: s.motion_name == "moving" and abs(s.dq[0]) > 0.05, 5.0)
    panda.stop()
    with pytest.raises(DeviceError, match="stopped"):
        move.result(5.0)
    state = panda.state()
    assert state.motion_name == "idle" and not state.dq.any() and abs(state.q[0] - target[0]) > 0.2


def test_commands_the_arm_cannot_do_are_refused_with_the_reason(panda):
    bad = _nudged(panda.joint_state().q, 3, 10.0)
    with pytest.raises(SafetyStop, match="panda_joint4"):
        panda.move_joints(bad)
    with pytest.raises(DeviceTimeout, match="over timeout_s"):
        panda.move_joints(_nudged(panda.joint_state().q, 0, 1.0), speed_scale=0.1, timeout_s=0.2)
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(SafetyStop, match="out of reach"):
        panda.move_pose(far)
    with pytest.raises(DeviceError, match="bad_request"):
        panda._query(command_key(panda.prefix, "move_joints"), "move_joints", 5.0, b"not json")
    move = InThread(panda.move_joints, _nudged(panda.joint_state().q, 0, 1.0), speed_scale=0.2)
    panda.wait_for_state(lambda s: s.motion_name == "moving", 5.0)
    with pytest.raises(DeviceError, match="busy"):
        panda.move_joints(PANDA_HOME)
    panda.stop()
    with pytest.raises(DeviceError):
        move.result(5.0)


def test_a_reflex_mid_move_faults_the_move_and_recover_clears_it(panda):
    move = InThread(panda.move_joints, _nudged(panda.joint_state().q, 0, 1.0), speed_scale=0.2)
    panda.wait_for_state(lambda s: s.motion_name == "moving", 5.0)
    panda.inject_fault("reflex")
    with pytest.raises(DeviceError, match="fault"):
        move.result(5.0)
    state = panda.wait_for_state(lambda s: s.mode_name == "reflex", 1.0)
    assert panda.safety_state() is SafetyState.PROTECTIVE_STOP and "cartesian_reflex" in state.error_names
    with pytest.raises(SafetyStop, match="reflex"):
        panda.move_joints(PANDA_HOME)
    assert panda.recover() is SafetyState.NORMAL
    panda.move_joints(_nudged(panda.joint_state().q, 0, 0.1), speed_scale=1.0)


def test_a_user_stop_must_be_released_before_recovery(panda):
    panda.inject_fault("user_stop")
    panda.wait_for_state(lambda s: s.mode_name == "user_stopped", 1.0)
    assert panda.safety_state() is SafetyState.EMERGENCY_STOP
    with pytest.raises(DeviceError, match="user stop"):
        panda.recover()
    panda.inject_fault("release_user_stop")
    assert panda.recover() is SafetyState.NORMAL


def test_gripper_moves_grasps_and_homes(panda):
    assert panda.gripper("move", width_m=0.04, speed_m_s=0.1).width_m == pytest.approx(0.04)
    grasp = panda.gripper("grasp", width_m=0.0, speed_m_s=0.1, force_n=20.0)
    assert grasp.object_detected and grasp.width_m == pytest.approx(0.0)
    assert panda.wait_for_state(lambda s: s.gripper_grasped, 1.0).gripper_width_m == pytest.approx(0.0)
    assert panda.gripper("home").width_m == pytest.approx(0.08)
    with pytest.raises(DeviceError, match="width"):
        panda.gripper("move", width_m=0.2)


def test_a_vanished_supervisor_session_brakes_the_arm(panda, link):
    """Dead-man: a second supervisor starts a move, then its session dies."""
    bridge, _ = link
    target = _nudged(panda.joint_state().q, 0, 1.5)
    other = zenoh.open(peer_config(connect=[bridge.endpoint]))
    token = other.liveliness().declare_token(supervisor_key(bridge.key_prefix, str(other.zid())))  # noqa: F841
    other.get(command_key(bridge.key_prefix, "move_joints"), lambda reply: None,
              payload=encode_request("move_joints", q=target, speed_scale=0.2), timeout=10.0)
    panda.wait_for_state(lambda s: s.motion_name == "moving", 5.0)
    other.close()
    state = panda.wait_for_state(lambda s: s.motion_name == "idle", 2.0)
    assert abs(state.q[0] - target[0]) > 0.2


def test_state_round_trip_is_measured_over_zenoh(link):
    bridge, _ = link
    rtt = measure_state_rtt(200, endpoint=bridge.endpoint, key_prefix=bridge.key_prefix)
    assert 0 < rtt["p50_ms"] <= rtt["p99_ms"] < 50.0


def test_camera_capture_comes_with_the_flange_pose(panda, sim_config):
    frame, T_base_flange = panda.capture(timeout_s=60.0)
    intr = sim_config.camera.intrinsics
    assert frame.colour.shape == (intr.height, intr.width, 3) and frame.depth.shape == (intr.height, intr.width)
    assert (frame.depth > 0).mean() > 0.2  # the table fills much of the view
    np.testing.assert_allclose(T_base_flange, panda.tool_pose().T_base_tool, atol=1e-6)
    assert json.loads(json.dumps(frame.depth_scale)) == sim_config.camera.depth_scale
