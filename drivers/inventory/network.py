"""Protocol-level probes of the networked services the cell configures, each under a short deadline.

- UR5: the RTDE protocol-version request ('V', version 2) and the controller version ('v'),
  checked against ``ur5.model``'s series; the dashboard's welcome line.
- xela_server: its WebSocket welcome message ``{"message": "Welcome"}``.
A service that accepts the TCP connection but does not answer within the deadline is its own
finding ("accepts TCP but does not answer"), with its own fix. The Panda bridge is probed over
Zenoh in ``panda_probe.py``. ``connect(host, port, timeout_s) -> socket`` is injectable.
"""

import json
import socket
import struct
import time
from typing import Callable
from urllib.parse import urlsplit

from config.schema import CellConfig
from config.ur_models import ur_model
from drivers.inventory.types import Finding

PROBE_TIMEOUT_S = 0.5
UR_RTDE_PORT, UR_DASHBOARD_PORT = 30004, 29999
RTDE_REQUEST_PROTOCOL_VERSION, RTDE_GET_URCONTROL_VERSION = 86, 118
DASHBOARD_WELCOME = "Connected: Universal Robots Dashboard Server"
HUNG_FIX = ("it is still booting or hung: wait for PolyScope to finish booting, else restart the controller "
            "(and check nothing else holds its port)")

Connect = Callable[[str, int, float], socket.socket]


class NoAnswer(Exception):
    """The peer accepted the connection but sent nothing (or too little) before the deadline."""


def tcp_connect(host: str, port: int, timeout_s: float) -> socket.socket:
    return socket.create_connection((host, port), timeout=timeout_s)


def _recv_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise NoAnswer(f"{len(data)} of {n} bytes")
        sock.settimeout(left)
        try:
            chunk = sock.recv(n - len(data))
        except socket.timeout:
            raise NoAnswer(f"{len(data)} of {n} bytes") from None
        if not chunk:
            raise NoAnswer("connection closed")
        data += chunk
    return data


def _rtde_request(sock: socket.socket, ptype: int, payload: bytes, deadline: float) -> bytes:
    sock.sendall(struct.pack(">HB", 3 + len(payload), ptype) + payload)
    size, reply_type = struct.unpack(">HB", _recv_exactly(sock, 3, deadline))
    body = _recv_exactly(sock, size - 3, deadline)
    if reply_type != ptype:
        raise NoAnswer(f"reply type {reply_type} to request {ptype}")
    return body


def rtde_version(host: str, timeout_s: float, connect: Connect = tcp_connect) -> tuple[bool, tuple[int, ...]]:
    """(protocol 2 accepted, controller version major.minor.bugfix.build)."""
    deadline = time.monotonic() + timeout_s
    with connect(host, UR_RTDE_PORT, timeout_s) as sock:
        accepted = _rtde_request(sock, RTDE_REQUEST_PROTOCOL_VERSION, struct.pack(">H", 2), deadline)
        version = struct.unpack(">IIII", _rtde_request(sock, RTDE_GET_URCONTROL_VERSION, b"", deadline)[:16])
    return bool(accepted and accepted[0]), version


def _rtde_finding(config: CellConfig, timeout_s: float, connect: Connect) -> Finding:
    host, arm = config.ur5.host, ur_model(config.ur5.model)
    accepted, version = rtde_version(host, timeout_s, connect)
    text = ".".join(map(str, version))
    series = "CB3" if version[0] < 5 else "e-Series"
    if not accepted:
        return Finding("ur5 rtde", False, f"{host}:{UR_RTDE_PORT} refused RTDE protocol 2 (controller {text})",
                       "update the controller software (RTDE protocol 2 needs PolyScope 3.10 / 5.4 or later)")
    if series != arm.series:
        return Finding("ur5 rtde", False, f"controller {text} at {host} is a {series}, but ur5.model is "
                       f"{config.ur5.model} ({arm.series})", "set ur5.model (and rtde_frequency_hz) to the arm "
                       "the cell really has")
    return Finding("ur5 rtde", True, f"{host}:{UR_RTDE_PORT} RTDE protocol 2, controller {text} ({series})")


def _dashboard_finding(config: CellConfig, timeout_s: float, connect: Connect) -> Finding:
    host, deadline = config.ur5.host, time.monotonic() + timeout_s
    with connect(host, UR_DASHBOARD_PORT, timeout_s) as sock:
        line = b""
        while not line.endswith(b"\n"):
            line += _recv_exactly(sock, 1, deadline)
    text = line.decode("utf-8", "replace").strip()
    if not text.startswith(DASHBOARD_WELCOME):
        return Finding("ur5 dashboard", False, f"{host}:{UR_DASHBOARD_PORT} answered {text!r}, not the dashboard's "
                       "welcome", "check ur5.host is the UR controller")
    return Finding("ur5 dashboard", True, f"{host}:{UR_DASHBOARD_PORT} {text}")


def _xela_finding(name: str, url: str, timeout_s: float) -> Finding:
    import websocket  # websocket-client, as the driver uses

    ws = websocket.create_connection(url, timeout=timeout_s)
    try:
        message = json.loads(ws.recv())
    except websocket.WebSocketTimeoutException:
        raise NoAnswer("no welcome message") from None
    finally:
        ws.close()
    if message.get("message") != "Welcome":
        return Finding(name, False, f"{url} sent {str(message)[:80]} first, not the welcome message",
                       "check tactile.websocket_url points at xela_server")
    return Finding(name, True, f"{url} xela_server welcome")


def _probe(name: str, where: str, fix: str, probe: Callable[[], Finding]) -> Finding:
    """Run one probe; the three ways it can fail become findings of their own."""
    try:
        return probe()
    except NoAnswer as exc:
        return Finding(name, False, f"{where} accepts TCP but does not answer ({exc})", HUNG_FIX)
    except (OSError, ValueError) as exc:  # refused, unreachable, timeout while connecting, bad handshake
        return Finding(name, False, f"nothing answers at {where} ({exc})", fix)
    except Exception as exc:  # websocket-client's own exceptions (handshake refused, closed)
        return Finding(name, False, f"{where}: {type(exc).__name__}: {exc}", fix)


def network_findings(config: CellConfig, connect: Connect | None = None,
                     timeout_s: float = PROBE_TIMEOUT_S) -> list[Finding]:
    connect = connect or tcp_connect
    host = config.ur5.host
    power = "power the UR5 controller, check the cable and ur5.host"
    findings = [
        _probe("ur5 rtde", f"{host}:{UR_RTDE_PORT}", power, lambda: _rtde_finding(config, timeout_s, connect)),
        _probe("ur5 dashboard", f"{host}:{UR_DASHBOARD_PORT}", power,
               lambda: _dashboard_finding(config, timeout_s, connect)),
    ]
    for t in config.tactile:
        if t.transport == "websocket":
            url = t.websocket_url
            where = f"{urlsplit(url).hostname}:{urlsplit(url).port or 5000}"
            findings.append(_probe(f"tactile {t.name} server", where, "start xela_server next to the CAN adapter, "
                                   "or fix tactile.websocket_url", lambda: _xela_finding(f"tactile {t.name} server",
                                                                                        url, timeout_s)))
    return findings
