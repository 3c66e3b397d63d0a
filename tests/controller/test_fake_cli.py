"""``cell fake``: each protocol fake runs on its own, the real client libraries talk to it,
and it stops cleanly on SIGINT and SIGTERM."""

import json
import re
import queue
import signal
import subprocess
import sys
import threading
import time

import pytest
import serial

from drivers.gripper import crc_ok
from drivers.tactile.contactile import tables as CT

HOST = "127.0.0.57"  # this module's own loopback address
STATUS_POLL = bytes.fromhex("09 03 07 D0 00 01 85 CF")  # Robotiq: read one status register


def _start(*args, ready: str):
    """Run ``cell fake ...`` and return (process, the line that says where it listens)."""
    proc = subprocess.Popen([sys.executable, "-m", "controller.cli", "fake", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    seen = []
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            break
        seen.append(line)
        if ready in line:
            return proc, line.strip()
    proc.kill()
    pytest.fail(f"cell fake {' '.join(args)} never said {ready!r}; it said: {''.join(seen)}")


def _stop(proc, signum) -> int:
    proc.send_signal(signum)
    try:
        return proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_fake_ur_serves_the_real_rtde_client_and_stops_on_signal(signum):
    import rtde_receive

    proc, where = _start("ur", "--host", HOST, "--lifetime-s", "60", ready="fake UR controller on")
    assert f"on {HOST}: RTDE 30004, dashboard 29999, script 30003" in where
    receive = rtde_receive.RTDEReceiveInterface(HOST)
    try:
        assert receive.isConnected() and len(receive.getActualQ()) == 6
        stamp = receive.getTimestamp()
        deadline = time.monotonic() + 5
        while receive.getTimestamp() == stamp and time.monotonic() < deadline:
            time.sleep(0.005)  # pacing the poll: the stream advances at the controller's rate
        assert receive.getTimestamp() > stamp
    finally:
        receive.disconnect()
    assert _stop(proc, signum) == 0


def test_fake_contactile_streams_frames_on_the_given_port(tmp_path):
    port = tmp_path / "ttyContactile"
    proc, where = _start("contactile", "--port", str(port), ready="fake contactile")
    try:
        assert str(port) in where
        with serial.Serial(str(port), timeout=2) as link:
            data = link.read(4096)
        assert CT.START in data and CT.END in data
    finally:
        assert _stop(proc, signal.SIGINT) == 0
    assert not port.exists()  # the pty link goes with the fake


def test_fake_robotiq_answers_a_modbus_status_read(tmp_path):
    port = tmp_path / "ttyRobotiq"
    proc, _ = _start("robotiq", "--port", str(port), ready="fake Robotiq")
    try:
        with serial.Serial(str(port), baudrate=115200, timeout=2) as link:
            link.write(STATUS_POLL)
            reply = link.read(7)
        assert reply[:3] == bytes([0x09, 0x03, 0x02]) and crc_ok(reply)
    finally:
        assert _stop(proc, signal.SIGTERM) == 0


def test_fake_xela_websocket_sends_server_messages():
    from websocket import create_connection

    proc, where = _start("xela", "--transport", "websocket", "--ws-port", "0", ready="fake xela")
    try:
        url = re.search(r"ws://\S+", where).group(0)
        ws = create_connection(url, timeout=5)
        try:
            messages = [json.loads(ws.recv()) for _ in range(3)]
        finally:
            ws.close()
        assert messages[0]["message"] == "Welcome" and messages[1]["1"]["taxels"] > 0  # xela_server's shapes
    finally:
        assert _stop(proc, signal.SIGINT) == 0
