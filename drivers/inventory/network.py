"""TCP probes of the networked services the cell configures (connect only, nothing sent).

``connect(host, port, timeout_s)`` is injectable; the default opens and closes
a TCP connection, so a probe proves something listens, not that it is healthy.
"""

import socket
from typing import Callable
from urllib.parse import urlsplit

from config.schema import CellConfig
from drivers.inventory.types import Finding

PROBE_TIMEOUT_S = 0.5
UR_RTDE_PORT = 30004

Connect = Callable[[str, int, float], None]


def tcp_connect(host: str, port: int, timeout_s: float) -> None:
    with socket.create_connection((host, port), timeout=timeout_s):
        pass


def _targets(config: CellConfig) -> list[tuple[str, str, int, str]]:
    """(name, host, port, fix) of each service to probe."""
    targets = [("ur5 rtde", config.ur5.host, UR_RTDE_PORT,
                "power the UR5 controller, check the cable and ur5.host; enable remote control on the pendant")]
    for t in config.tactile:
        if t.transport == "websocket":
            url = urlsplit(t.websocket_url)
            targets.append((f"tactile {t.name} server", url.hostname or "127.0.0.1", url.port or 5000,
                            "start xela_server next to the CAN adapter, or fix tactile.websocket_url"))
    return targets


def network_findings(config: CellConfig, connect: Connect | None = None,
                     timeout_s: float = PROBE_TIMEOUT_S) -> list[Finding]:
    connect = connect or tcp_connect
    findings = []
    for name, host, port, fix in _targets(config):
        try:
            connect(host, port, timeout_s)
        except OSError as exc:
            findings.append(Finding(name, False, f"nothing answers at {host}:{port} ({exc})", fix))
        else:
            findings.append(Finding(name, True, f"{host}:{port} accepts connections"))
    return findings
