"""The Zenoh TLS settings the bridge and client use (1.x keys), over real sessions.

Certificates are made on the fly with the openssl command line; skipped without it.
"""

import shutil
import threading

import pytest
import zenoh

from drivers.zenoh_config import TlsFiles, peer_config
from sim_fakes.panda import free_tcp_endpoint
from tests.pki_support import make_pki

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """A CA, a bridge certificate for localhost and a supervisor client certificate."""
    return make_pki(tmp_path_factory.mktemp("pki"), {"bridge": "DNS:localhost,IP:127.0.0.1", "supervisor": "DNS:supervisor"})


def _answers(endpoint: str, server_tls: TlsFiles, client_tls: TlsFiles) -> bool:
    """Whether a query over ``endpoint`` gets its reply (sessions connect asynchronously)."""
    with zenoh.open(peer_config(listen=[endpoint], tls=server_tls)) as server, \
            zenoh.open(peer_config(connect=[endpoint], tls=client_tls)) as client:
        server.declare_queryable("t/ping", lambda q: q.reply("t/ping", b"pong"))
        linked = threading.Event()
        with client.info.declare_transport_events_listener(lambda e: linked.set(), history=True):
            if not linked.wait(1.5):  # a refused handshake never links; a good one does in ms
                return False
        reply = client.get("t/ping", timeout=2.0).recv()
        return reply.ok is not None and reply.ok.payload.to_bytes() == b"pong"


def test_tls_and_mutual_tls_sessions_connect_and_untrusted_clients_do_not(pki):
    d = str(pki) + "/"
    host = lambda: free_tcp_endpoint().replace("tcp/127.0.0.1", "tls/localhost")  # noqa: E731
    server = TlsFiles(certificate=d + "bridge.pem", private_key=d + "bridge.key")
    assert _answers(host(), server, TlsFiles(root_ca=d + "ca.pem"))
    mutual = TlsFiles(d + "ca.pem", d + "bridge.pem", d + "bridge.key")
    assert _answers(host(), mutual, TlsFiles(d + "ca.pem", d + "supervisor.pem", d + "supervisor.key"))
    assert not _answers(host(), mutual, TlsFiles(root_ca=d + "ca.pem"))
