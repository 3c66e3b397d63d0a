"""Bounded start-up for ur_rtde: a port probe and a deadline around blocking constructors.

Two facts shape this module (REFERENCE.md, and checked here with ur_rtde 1.6.5):
- A server that accepts but never answers makes the ur_rtde constructors block for
  ever, and they hold the GIL, so a watchdog *thread* never gets to run.
- The blocking reads inside them are plain ``recv`` calls. A SIGALRM (Python installs
  its handlers without SA_RESTART) makes that ``recv`` fail with EINTR, asio raises
  ``Interrupted system call`` and the constructor throws: ``call_with_deadline``
  arms ITIMER_REAL around the call, in the main thread only (signals are delivered
  there). The previous SIGALRM handler and timer (pytest-timeout uses them) are restored.

The probe runs first and catches the common cases in plain Python with socket
timeouts: nothing listening, no route, and a controller that accepts but stays
silent (dashboard welcome line, then an RTDE handshake up to the first data package).
"""

import signal
import socket
import struct
import threading
import time

from core.errors import DeviceError, DeviceTimeout

RTDE_PORT, DASHBOARD_PORT = 30004, 29999


def call_with_deadline(fn, timeout_s: float, what: str):
    """``fn()`` with blocking socket reads interrupted after ``timeout_s``.

    Outside the main thread no signal can be aimed at the call: it runs unguarded
    (the probe is then the only protection). Sleeps inside ur_rtde restart after a
    signal, so a hang in a sleep loop is not cut short; the probe covers those cases.
    """
    if threading.current_thread() is not threading.main_thread():
        return fn()
    fired = []
    previous_handler = signal.signal(signal.SIGALRM, lambda *_: fired.append(time.monotonic()))
    previous_delay, previous_interval = signal.setitimer(signal.ITIMER_REAL, timeout_s)
    started = time.monotonic()
    try:
        return fn()
    except RuntimeError as e:
        # The Python-level handler may not have run yet when the C++ call returns: judge by time too.
        if fired or time.monotonic() - started >= timeout_s - 1e-3:
            raise DeviceTimeout(f"{what} did not finish within {timeout_s:.1f} s ({e}); the controller "
                                "accepts connections but does not answer: restart it or check the network") from e
        raise
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous_handler)
        if previous_delay > 0:  # give the earlier timer back what is left of it
            left = max(previous_delay - (time.monotonic() - started), 1e-3)
            signal.setitimer(signal.ITIMER_REAL, left, previous_interval)


def probe_controller(host: str, timeout_s: float) -> None:
    """Raise DeviceError / DeviceTimeout unless the dashboard and RTDE servers answer."""
    deadline = time.monotonic() + timeout_s
    with _connect(host, DASHBOARD_PORT, deadline) as s:
        _read_until(s, b"\n", deadline, host, DASHBOARD_PORT, "the dashboard welcome line")
    with _connect(host, RTDE_PORT, deadline) as s:
        s.sendall(_package(ord("V"), struct.pack(">H", 2)))
        _read_package(s, ord("V"), deadline, host, "an answer to the protocol version request")
        s.sendall(_package(ord("O"), struct.pack(">d", 10.0) + b"timestamp"))
        _read_package(s, ord("O"), deadline, host, "an answer to an output recipe")
        s.sendall(_package(ord("S")))
        _read_package(s, ord("S"), deadline, host, "an answer to start")
        _read_package(s, ord("U"), deadline, host, "the first data package")


def _package(ptype: int, payload: bytes = b"") -> bytes:
    return struct.pack(">HB", 3 + len(payload), ptype) + payload


def _connect(host: str, port: int, deadline: float) -> socket.socket:
    try:
        return socket.create_connection((host, port), timeout=max(deadline - time.monotonic(), 0.01))
    except ConnectionRefusedError as e:
        raise DeviceError(f"UR controller {host}: nothing listens on port {port} ({e.strerror}); check that the "
                          "controller is on, its IP is ur5.host and PolyScope has booted") from e
    except (socket.timeout, TimeoutError) as e:
        raise DeviceTimeout(f"UR controller {host}:{port} did not accept a connection in time; check the cable, "
                            "the IP (ur5.host) and the subnet") from e
    except OSError as e:
        raise DeviceError(f"UR controller {host}:{port}: cannot connect ({e}); check ur5.host and the network") from e


def _recv(s: socket.socket, deadline: float, host: str, port: int, what: str) -> bytes:
    s.settimeout(max(deadline - time.monotonic(), 0.001))
    try:
        data = s.recv(4096)
    except (socket.timeout, TimeoutError) as e:
        raise DeviceTimeout(f"UR controller {host}:{port} accepted but sent no {what} in time; it is hung: "
                            "restart the controller (or the fake) and reconnect") from e
    except OSError as e:
        raise DeviceError(f"UR controller {host}:{port} dropped the connection while waiting for {what} ({e})") from e
    if not data:
        raise DeviceError(f"UR controller {host}:{port} closed the connection before sending {what}")
    return data


def _read_until(s, marker: bytes, deadline: float, host: str, port: int, what: str) -> bytes:
    data = b""
    while marker not in data:
        data += _recv(s, deadline, host, port, what)
    return data


def _read_package(s, ptype: int, deadline: float, host: str, what: str) -> bytes:
    """Read packages until one of ``ptype`` arrives (text messages may come first)."""
    buf = b""
    while True:
        while len(buf) < 3 or len(buf) < struct.unpack(">H", buf[:2])[0]:
            buf += _recv(s, deadline, host, RTDE_PORT, what)
        size, got = struct.unpack(">HB", buf[:3])
        if size < 3:
            raise DeviceError(f"UR controller {host}:{RTDE_PORT} sent a corrupt package (size {size}) "
                              f"instead of {what}")
        if got == ptype:
            return buf[3:size]
        buf = buf[size:]
