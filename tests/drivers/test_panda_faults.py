"""Panda bridge faults over real Zenoh: the bridge killed idle and mid-command, no bridge at
all, a clean shutdown, and the libfranka backend without pylibfranka. Each test owns its
bridge process, so killing it disturbs nothing else."""

import subprocess
import sys
import time

import numpy as np
import pytest

from bench.zenoh_rtt import measure_state_rtt
from core.errors import DeviceError, DeviceTimeout
from drivers.interfaces import SafetyState
from drivers.panda import INSTALL_HINT, LibfrankaBackend
from planning.trajectories import MotionLimits
from sim_fakes.panda import ROOT, SimBridgeProcess, free_tcp_endpoint
from tests.panda_helpers import InThread, bridge_and_client, client_for

DETECTION_LIMIT_S = 1.0


def _wait_until(predicate, limit_s: float, what: str) -> float:
    """Seconds until ``predicate()`` holds, polled every ms (it reads the client's observable state)."""
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > limit_s:
            raise AssertionError(f"{what} not within {limit_s} s")
        time.sleep(0.001)
    return time.monotonic() - t0


def _wait_disconnected(client, limit_s: float) -> float:
    return _wait_until(lambda: client.safety_state() is SafetyState.DISCONNECTED, limit_s, "bridge death detected")


def test_a_killed_bridge_is_detected_within_1s_and_the_next_call_fails(sim_config, tmp_path):
    with bridge_and_client(sim_config, tmp_path) as (bridge, client):
        assert client.safety_state() is SafetyState.NORMAL
        killed = time.monotonic()
        bridge.kill()
        detected_s = time.monotonic() - killed + _wait_disconnected(client, DETECTION_LIMIT_S)
        assert detected_s < DETECTION_LIMIT_S
        print(f"bridge death detected after {detected_s * 1e3:.1f} ms")
        assert not client.bridge_alive and not client.health().ok
        with pytest.raises(DeviceError, match="vanished"):
            client.joint_state()
        with pytest.raises(DeviceError, match="vanished"):
            client.move_joints(client.config.joint_limits.q_min)

        # The same endpoint comes back: the client sees the token again and works on.
        with SimBridgeProcess(bridge.endpoint, key_prefix=bridge.key_prefix, max_seconds=40.0,
                              log_path=tmp_path / "bridge2.log"):
            seen_s = _wait_until(lambda: client.bridge_alive, 30.0, "the restarted bridge seen")
            print(f"restarted bridge seen after {seen_s:.2f} s")
            state = client.wait_for_state(lambda s: True, 5.0)
            assert client.safety_state() is SafetyState.NORMAL and state.mode_name == "idle"


def test_a_bridge_killed_mid_move_ends_the_call_with_a_clear_error_at_once(sim_config, tmp_path):
    with bridge_and_client(sim_config, tmp_path) as (bridge, client):
        target = client.joint_state().q + np.array([1.5, 0, 0, 0, 0, 0, 0])
        move = InThread(client.move_joints, target, speed_scale=0.1, timeout_s=20.0)
        client.wait_for_state(lambda s: s.motion_name == "moving", 5.0)
        killed = time.monotonic()
        bridge.kill()
        with pytest.raises(DeviceError, match="move_joints was cut off.*vanished"):
            move.result(DETECTION_LIMIT_S + 1.0)
        assert move.ended_at - killed < DETECTION_LIMIT_S
        assert client.safety_state() is SafetyState.DISCONNECTED


def test_sigterm_brakes_and_exits_cleanly_and_the_client_sees_it_go(sim_config, tmp_path):
    with bridge_and_client(sim_config, tmp_path) as (bridge, client):
        move = InThread(client.move_joints, client.joint_state().q + 1.0 * np.eye(7)[0], speed_scale=0.1)
        client.wait_for_state(lambda s: s.motion_name == "moving", 5.0)
        assert bridge.terminate(timeout_s=5.0) == 0
        with pytest.raises(DeviceError):  # "stopped" (braked on shutdown) or "cut off"
            move.result(3.0)
        _wait_disconnected(client, DETECTION_LIMIT_S)
    assert "panda bridge stopped" in (tmp_path / "bridge.log").read_text()


def test_connect_without_a_bridge_times_out_with_advice(sim_config):
    client = client_for(sim_config, SimBridgeProcess(free_tcp_endpoint()), connect_timeout_s=0.5)
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="cell bridge panda"):
        client.connect()
    assert time.monotonic() - t0 < 5.0 and not client.connected


def test_measure_state_rtt_starts_its_own_bridge():
    rtt = measure_state_rtt(100)
    assert 0 < rtt["p50_ms"] <= rtt["p99_ms"] < 50.0 and rtt["samples"] == 100


def test_libfranka_backend_without_pylibfranka_says_how_to_get_it(sim_config):
    try:
        import pylibfranka  # noqa: F401
        pytest.skip("pylibfranka is installed here")
    except ImportError:
        pass
    lim = sim_config.panda.joint_limits
    backend = LibfrankaBackend("172.16.0.2", MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max),
                               servo_timeout_s=0.1)
    with pytest.raises(DeviceError, match="pylibfranka 0.21"):
        backend.start()
    run = subprocess.run([sys.executable, "-m", "controller.cli", "bridge", "panda", "--backend", "libfranka",
                          "--endpoint", free_tcp_endpoint(), "--max-seconds", "5"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert run.returncode == 1 and INSTALL_HINT[:40] in run.stderr
