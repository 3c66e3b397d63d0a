"""``cell doctor``'s protocol-level probes against the protocol fakes: what answers, what only
accepts TCP, what is not there."""

import time

import pytest

from config.hand_geometry import taxel_layout
from drivers.inventory import device_findings, network_findings, panda_bridge_finding
from drivers.inventory.network import HUNG_FIX
from sim_fakes.gripper import FakeRobotiq
from sim_fakes.panda.bridge_process import SimBridgeProcess, free_tcp_endpoint
from sim_fakes.pty_peer import PtyPeer
from sim_fakes.tactile import FakeContactile, FakeXelaServer, ScriptedPress
from tests.ur5_support import fake_controller

UR5E = "127.0.0.114"  # a fake UR5e that answers
MUTE = "127.0.0.115"  # accepts TCP, never answers
NOBODY = "127.0.0.116"  # nothing listens


def _config(sim_config, tactile=None, gripper=None, panda=None, **ur5):
    """The sim config with some sections replaced (model_copy: the sections are checked on their own)."""
    update = {"ur5": sim_config.ur5.model_copy(update=ur5)}
    update.update({k: v for k, v in dict(tactile=tactile, gripper=gripper, panda=panda).items() if v is not None})
    return sim_config.model_copy(update=update)


def _by_name(findings):
    return {f.name: f for f in findings}


def test_the_controller_version_is_read_and_checked_against_the_model(sim_config):
    with fake_controller(UR5E, model="ur5e"):
        good = _by_name(network_findings(_config(sim_config, host=UR5E, model="ur5e")))
        assert good["ur5 rtde"].ok and "controller 5.11.1.108318 (e-Series)" in good["ur5 rtde"].detail
        assert good["ur5 dashboard"].ok and "Universal Robots Dashboard Server" in good["ur5 dashboard"].detail
        wrong = _by_name(network_findings(_config(sim_config, host=UR5E, model="ur5", rtde_frequency_hz=125)))
        assert not wrong["ur5 rtde"].ok and "is a e-Series, but ur5.model is ur5" in wrong["ur5 rtde"].detail


def test_a_controller_that_accepts_tcp_but_never_answers_is_its_own_finding(sim_config):
    with fake_controller(MUTE, mute=True):
        t0 = time.monotonic()
        found = _by_name(network_findings(_config(sim_config, host=MUTE), timeout_s=0.3))
        assert time.monotonic() - t0 < 2.0
    for name in ("ur5 rtde", "ur5 dashboard"):
        assert not found[name].ok and "accepts TCP but does not answer" in found[name].detail
        assert found[name].fix == HUNG_FIX


def test_nothing_listening_is_reported_as_such(sim_config):
    found = _by_name(network_findings(_config(sim_config, host=NOBODY)))
    assert "nothing answers at 127.0.0.116:30004" in found["ur5 rtde"].detail
    assert "power the UR5" in found["ur5 rtde"].fix


def test_the_xela_server_welcome(sim_config):
    xela = next(s for s in sim_config.tactile if s.kind == "xela")
    with FakeXelaServer(xela, ScriptedPress(taxel_layout(xela, sim_config.gripper.finger))) as server:
        config = _config(sim_config, [xela.model_copy(update={"transport": "websocket", "websocket_url": server.url})],
                         host=NOBODY)
        found = _by_name(network_findings(config))
    assert found["tactile xela server"].ok and "welcome" in found["tactile xela server"].detail


def test_the_gripper_status_read_and_a_silent_bus(sim_config):
    gripper = sim_config.gripper
    with FakeRobotiq(gripper, time_scale=50.0) as fake:
        (found,) = device_findings(_config(sim_config, gripper=gripper.model_copy(update={"port": fake.port})))
    assert found.ok and "not activated" in found.detail
    peer = PtyPeer("silent-rs485")  # a port with nothing on the bus
    try:
        (found,) = device_findings(_config(sim_config, gripper=gripper.model_copy(update={"port": peer.path})),
                                   timeout_s=0.1)
    finally:
        peer.close()
    assert not found.ok and "RS-485 wiring" in found.fix


def test_a_contactile_frame_and_a_silent_controller(sim_config):
    cfg = next(s for s in sim_config.tactile if s.kind == "contactile")
    with FakeContactile(cfg, ScriptedPress(taxel_layout(cfg, sim_config.gripper.finger)), rate_hz=250) as fake:
        config = _config(sim_config, [cfg.model_copy(update={"transport": "serial", "port": fake.port})],
                         sim_config.gripper.model_copy(update={"port": "sim"}))
        (found,) = device_findings(config)
        assert found.ok and "PTSCOM 2.0 frame" in found.detail and "pillars 9 + 9" in found.detail
        fake.streaming = False
        (found,) = device_findings(config, timeout_s=0.2)
    assert not found.ok and "sends nothing" in found.detail


def test_the_panda_bridge_state_over_zenoh(sim_config):
    with SimBridgeProcess(max_seconds=30) as bridge:
        config = _config(sim_config, panda=sim_config.panda.model_copy(
            update={"bridge_endpoint": bridge.endpoint, "key_prefix": bridge.key_prefix}))
        deadline, found = time.monotonic() + 15.0, None
        while time.monotonic() < deadline:  # the bridge process needs a moment to start
            found = panda_bridge_finding(config)
            if found.ok:
                break
        assert found.ok and "state seq" in found.detail
    config = _config(sim_config, panda=config.panda.model_copy(update={"bridge_endpoint": free_tcp_endpoint()}))
    found = panda_bridge_finding(config, timeout_s=0.3)
    assert not found.ok and "cell bridge panda" in found.fix
