"""Access control and TLS live, with certificates made by `cell certs` (make_cell_certs) and the
shipped ACL profile: an operator's command is accepted, a viewer may watch but its command never
reaches the supervisor, a certificate with an unknown name sees nothing, and a client without a
certificate (or with one from another CA) cannot connect."""

import shutil
import threading

import pytest

from controller.operating import CellClient, attach, make_cell_certs
from controller.supervisor import Command, RunRecord, State, Supervisor
from core.errors import CellError, DeviceTimeout
from drivers.zenoh_config import TlsFiles
from sim_fakes.panda import free_tcp_endpoint
from tests.controller.operating_support import Station, operating_config
from tests.controller.supervisor_support import RecordingPhase, ScriptedDevices, wait_for

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
CELL = "acltest"


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    out = tmp_path_factory.mktemp("pki")
    return make_cell_certs(out, cell_id=CELL, operators=["alice"], viewers=["carol"], hosts=["localhost", "127.0.0.1"],
                           days=2)


def _tls(certs, role, name):
    cert, key = certs.pair(role, name)
    return TlsFiles(str(certs.ca), str(cert), str(key))


@pytest.fixture
def served(sim_config, certs, tmp_path):
    """A supervisor idling in Execute behind the TLS + ACL operating session."""
    cert, key = certs.pair("supervisor", "supervisor")
    endpoint = free_tcp_endpoint().replace("tcp/127.0.0.1", "tls/localhost")
    config = operating_config(sim_config, cell_id=CELL, listen=[endpoint], tls_root_ca=str(certs.ca),
                              tls_certificate=str(cert), tls_private_key=str(key), operators=["alice"],
                              viewers=["carol"])
    record = RunRecord.create(tmp_path, config_yaml="name: t\n", label="acl")
    gate = threading.Event()
    sup = Supervisor([RecordingPhase("explore", steps=3, gate=gate)], ScriptedDevices(), record, watch_period_s=0.01)
    thread = threading.Thread(target=lambda: sup.run(timeout_s=60), daemon=True)
    with attach(sup, config, record) as operating:
        thread.start()
        sup.post(Command.START)
        # the status follows the state once the event is on disk (the record fsyncs first)
        wait_for(lambda: operating.status.latest["state"] == "execute", what="execute published")
        yield sup, endpoint
        sup.post_nowait(Command.ABORT, source="teardown")
        gate.set()
        thread.join(10)
    record.close()


def test_an_operator_certificate_may_command(served, certs):
    sup, endpoint = served
    station = Station(endpoint, CELL, _tls(certs, "operator", "alice"))
    try:
        reply = station.send("hold")
        assert reply.get("accepted") is True and reply["state"] == "holding", reply
        wait_for(lambda: sup.state is State.HELD, what="held")
    finally:
        station.close()


def test_a_viewer_watches_but_its_command_never_reaches_the_supervisor(served, certs):
    sup, endpoint = served
    with CellClient(endpoint, CELL, _tls(certs, "viewer", "carol")) as viewer:
        now = viewer.status()
        assert now["state"] == "execute", now
        with pytest.raises(CellError, match="only operator certificates"):
            viewer.command("abort", timeout_s=1.0)
    assert sup.state is State.EXECUTE
    assert not [e for e in sup.record.events() if e["kind"] == "command" and e["source"].startswith("zenoh")]


def test_a_certificate_with_an_unknown_name_links_but_sees_nothing(served, certs, tmp_path):
    _, endpoint = served
    extra = make_cell_certs(tmp_path / "other-names", cell_id=CELL, operators=["mallory"], viewers=[],
                            hosts=["localhost"], days=1)
    # mallory's certificate is signed by a different CA: the handshake fails
    with pytest.raises(DeviceTimeout, match="TLS handshake"):
        CellClient(endpoint, CELL, TlsFiles(str(certs.ca), *map(str, extra.pair("operator", "mallory"))),
                   connect_timeout_s=1.0)
    # the cell's own bridge certificate is valid but its name has no role in the ACL
    with CellClient(endpoint, CELL, _tls(certs, "bridge", "bridge")) as stranger:
        assert stranger.status(timeout_s=0.5) is None
        with pytest.raises(DeviceTimeout):
            stranger.command("abort", timeout_s=0.5)


def test_a_client_without_a_certificate_cannot_connect(served, certs):
    _, endpoint = served
    with pytest.raises(DeviceTimeout, match="no supervisor reachable"):
        CellClient(endpoint, CELL, TlsFiles(root_ca=str(certs.ca)), connect_timeout_s=1.0)
