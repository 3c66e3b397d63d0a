"""Zenoh session configuration for the cell: explicit peers, no discovery.

A default Zenoh peer listens on every interface and scouts by multicast; the cell
never wants either (a stray peer on the plant network must not see the robots),
so every session names its endpoints and turns scouting and gossip off.

The link lease bounds how long a silently dead peer (cable pulled, host frozen)
stays "alive": a killed process closes its TCP socket and is seen at once, but
only the lease catches a link that just goes quiet.
"""

import json
from dataclasses import dataclass

import zenoh

# Reconnect quickly when the other side (re)starts: 100 ms, doubling to 500 ms.
CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}
KEEP_ALIVES_PER_LEASE = 4


@dataclass(frozen=True)
class TlsFiles:
    """PEM files for ``tls/host:port`` endpoints (paths; empty = not used).

    Listening side (the bridge): ``certificate`` and ``private_key`` are required;
    a ``root_ca`` there makes it demand client certificates signed by that CA (mutual
    TLS). Connecting side (the supervisor): ``root_ca`` verifies the bridge's
    certificate (its name must match the endpoint host); ``certificate`` and
    ``private_key`` are presented for mutual TLS.
    """

    root_ca: str = ""
    certificate: str = ""
    private_key: str = ""


def peer_config(*, listen=(), connect=(), lease_s: float = 1.0, tls: TlsFiles | None = None) -> zenoh.Config:
    """A peer session listening on ``listen`` and connecting to ``connect`` endpoints only."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("peer"))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    cfg.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
    lease_ms = max(100, int(round(lease_s * 1000)))
    cfg.insert_json5("transport/link/tx/lease", str(lease_ms))
    cfg.insert_json5("transport/link/tx/keep_alive", str(KEEP_ALIVES_PER_LEASE))
    if tls is not None and any((tls.root_ca, tls.certificate, tls.private_key)):
        _insert_tls(cfg, tls, listening=bool(listen))
    return cfg


def _insert_tls(cfg: zenoh.Config, tls: TlsFiles, *, listening: bool) -> None:
    # Zenoh 1.x key names (the 0.x names such as server_certificate are refused).
    base = "transport/link/tls"
    if tls.root_ca:
        cfg.insert_json5(f"{base}/root_ca_certificate", json.dumps(tls.root_ca))
    side = "listen" if listening else "connect"
    if tls.certificate and tls.private_key:
        cfg.insert_json5(f"{base}/{side}_certificate", json.dumps(tls.certificate))
        cfg.insert_json5(f"{base}/{side}_private_key", json.dumps(tls.private_key))
    mutual = bool(tls.root_ca) if listening else bool(tls.certificate and tls.private_key)
    cfg.insert_json5(f"{base}/enable_mtls", json.dumps(mutual))
    cfg.insert_json5(f"{base}/verify_name_on_connect", "true")
