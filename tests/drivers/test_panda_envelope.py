"""The Panda bridge's own envelope and who may command it, over real Zenoh sessions: a servo
setpoint or a command outside the workspace box is refused inside the bridge and answered with
the reason; the bridge refuses to listen beyond loopback without mutual TLS; with TLS only the
supervisor's certificate can command it."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
import zenoh

from config.safety_limits import panda_safety_limits
from controller.cli import main
from core.errors import ConfigError, DeviceTimeout, SafetyStop
from drivers.panda import PandaZenoh, check_listen_policy, command_key, encode_request, encode_servo
from drivers.zenoh_config import TlsFiles, peer_config
from planning.envelope import Envelope
from sim_fakes.panda import SimBridgeProcess, free_tcp_endpoint
from sim_fakes.world import PANDA_HOME
from tests.panda_helpers import CONNECT_TIMEOUT_S, bridge_and_client
from tests.pki_support import make_pki

needs_openssl = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")


@pytest.fixture(scope="module")
def link(sim_config, tmp_path_factory):
    with bridge_and_client(sim_config, tmp_path_factory.mktemp("bridge")) as (bridge, client):
        yield bridge, client


@pytest.fixture(scope="module")
def envelope(sim_config):
    return Envelope(panda_safety_limits(sim_config))


def _lowered(envelope, q, clearance_m: float) -> np.ndarray:
    """Joints with the lowest tool point (flange, camera) ``clearance_m`` over the box floor."""
    T = envelope.model.fk(q)
    T[2, 3] -= envelope.world_points(q)[:, 2].min() - (envelope.limits.workspace.min[2] + clearance_m)
    solution = envelope.model.ik(T, q_seed=q)
    assert solution.success
    return solution.q


def test_a_servo_setpoint_outside_the_box_is_refused_and_answered(link, envelope):
    _, client = link
    floor = envelope.limits.workspace.min[2]
    q_near = _lowered(envelope, np.array(PANDA_HOME), 0.001)
    client.move_joints(q_near, speed_scale=1.0, timeout_s=10.0)
    q0 = client.joint_state().q
    outside = _lowered(envelope, q0, -0.001)  # 2 mm down in one 5 ms step: within the speed limits
    client.servo_joints(outside)  # 1 mm under the box floor: the bridge must refuse it
    refusal = client.wait_for_servo_refusal(5.0)
    assert refusal is not None, "the bridge did not answer the refused setpoint"
    assert refusal["kind"] == "safety" and refusal["quantity"].endswith(".z_m"), refusal
    assert "outside the workspace" in refusal["message"] and refusal["limit"] == pytest.approx(floor)
    seen = client.state().seq
    state = client.wait_for_state(lambda s: s.seq > seen + 40 and s.motion_name == "idle", 3.0)  # 0.2 s later
    assert envelope.world_points(state.q)[:, 2].min() >= floor - 1e-6  # the refused setpoint never ran
    assert np.allclose(state.q, q0, atol=1e-6)
    client.move_joints(PANDA_HOME, speed_scale=1.0, timeout_s=10.0)


def test_a_command_outside_the_box_is_refused_with_the_reason(link, envelope):
    _, client = link
    low = _lowered(envelope, np.array(PANDA_HOME), -0.02)
    with pytest.raises(SafetyStop, match=r"bridge \(safety\).*outside the workspace"):
        client.move_joints(low, speed_scale=1.0, timeout_s=10.0)
    assert np.allclose(client.joint_state().q, PANDA_HOME, atol=1e-6)


def test_listening_beyond_loopback_needs_mutual_tls(tmp_path):
    assert check_listen_policy("tcp/127.0.0.1:7447", None, "supervisor") is False
    assert check_listen_policy("tcp/[::1]:7447", None, "supervisor") is False
    with pytest.raises(ConfigError, match=r"(?s)needs mutual TLS.*tls/ endpoint.*openssl req"):
        check_listen_policy("tcp/0.0.0.0:7447", None, "supervisor")
    files = {name: tmp_path / f"{name}.pem" for name in ("ca", "cert", "key")}
    for f in files.values():
        f.write_text("x")
    with pytest.raises(ConfigError, match="panda.tls_root_ca"):
        check_listen_policy("tls/192.168.1.20:7447", TlsFiles("", str(files["cert"]), str(files["key"])), "supervisor")
    with pytest.raises(ConfigError, match="does not exist"):
        check_listen_policy("tls/192.168.1.20:7447", TlsFiles(str(tmp_path / "no.pem"), str(files["cert"]),
                                                             str(files["key"])), "supervisor")
    tls = TlsFiles(str(files["ca"]), str(files["cert"]), str(files["key"]))
    assert check_listen_policy("tls/192.168.1.20:7447", tls, "supervisor") is True


def test_the_bridge_command_refuses_a_non_loopback_endpoint_without_tls(capsys):
    endpoint = free_tcp_endpoint().replace("127.0.0.1", "0.0.0.0")
    assert main(["bridge", "panda", "--backend", "sim", "--endpoint", endpoint, "--max-seconds", "2"]) == 1
    err = capsys.readouterr().err
    assert f"refuses to listen on {endpoint}" in err and "openssl" in err


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """A CA, the bridge's certificate for localhost, the supervisor's and an intruder's client certificates."""
    return make_pki(tmp_path_factory.mktemp("pki"), {"bridge": "DNS:localhost,IP:127.0.0.1", "supervisor": "DNS:supervisor",
                                                      "intruder": "DNS:intruder"})


def _tls_client(sim_config, bridge, pki, who: str, connect_timeout_s: float) -> PandaZenoh:
    cfg = sim_config.panda.model_copy(update={"connect_timeout_s": connect_timeout_s,
                                              "tls_root_ca": str(pki / "ca.pem"),
                                              "tls_certificate": str(pki / f"{who}.pem"),
                                              "tls_private_key": str(pki / f"{who}.key")})
    return PandaZenoh(cfg, endpoint=bridge.endpoint, key_prefix=bridge.key_prefix)


@needs_openssl
def test_only_the_supervisor_certificate_can_command_the_bridge(sim_config, pki, tmp_path):
    config = yaml.safe_load(Path("config/sim.yaml").read_text())
    config["panda"].update(tls_root_ca=str(pki / "ca.pem"), tls_certificate=str(pki / "bridge.pem"),
                           tls_private_key=str(pki / "bridge.key"), supervisor_cert_cn="supervisor")
    (tmp_path / "tls.yaml").write_text(yaml.safe_dump(config))
    endpoint = free_tcp_endpoint().replace("tcp/127.0.0.1", "tls/localhost")
    bridge = SimBridgeProcess(endpoint, max_seconds=50, log_path=tmp_path / "bridge.log",
                              extra_args=("--config", str(tmp_path / "tls.yaml")))
    with bridge:
        supervisor = _tls_client(sim_config, bridge, pki, "supervisor", CONNECT_TIMEOUT_S)
        supervisor.connect()
        try:
            q = np.array(supervisor.joint_state().q)
            q[0] += 0.05
            supervisor.move_joints(q, speed_scale=1.0, timeout_s=5.0)  # the supervisor commands
            intruder = _tls_client(sim_config, bridge, pki, "intruder", 3.0)
            with pytest.raises(DeviceTimeout, match="no Panda bridge answered"):
                intruder.connect()  # a valid certificate of the same CA, but not the supervisor's
            # Its raw commands get no answer, and its setpoints do not move the arm.
            tls = TlsFiles(str(pki / "ca.pem"), str(pki / "intruder.pem"), str(pki / "intruder.key"))
            with zenoh.open(peer_config(connect=[bridge.endpoint], tls=tls)) as session:
                far = (q + 0.3).tolist()
                replies = list(session.get(command_key(bridge.key_prefix, "move_joints"), timeout=2.0,
                                           payload=encode_request("move_joints", q=far, speed_scale=1.0,
                                                                  timeout_s=5.0)))
                assert replies == []
                session.put(f"{bridge.key_prefix}/servo", encode_servo(1, q + 0.001))
            assert np.allclose(supervisor.joint_state().q, q, atol=1e-6)
            assert supervisor.state().motion_name == "idle"
        finally:
            supervisor.close()
