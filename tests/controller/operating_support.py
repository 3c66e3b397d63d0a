"""Helpers for the operating tests: a config with the operating session on a free loopback port,
devices whose acting-state work can be held at a gate (to catch the supervisor in an acting state),
and a station child process that sends commands over Zenoh from a second process."""

import json
import subprocess
import sys
import threading
from pathlib import Path

from config.operating import OperatingConfig
from sim_fakes.panda import free_tcp_endpoint
from tests.controller.supervisor_support import ScriptedDevices, wait_for

REPO = Path(__file__).resolve().parents[2]


def operating_config(sim_config, **fields):
    """``sim_config`` with an enabled operating session on a fresh loopback port (no recording)."""
    op = dict(enabled=True, listen=[free_tcp_endpoint()], record=False, health_period_s=0.05) | fields
    return sim_config.model_copy(update={"operating": OperatingConfig(**op)})


class GatedDevices(ScriptedDevices):
    """ScriptedDevices whose ``start``, ``stop_motion``, ``safe_home`` and the unholding health check
    wait at a gate while it is closed (``close_gate(name)``); ``entered[name]`` is set on arrival."""

    GATES = ("start", "stop_motion", "safe_home", "unholding")

    def __init__(self):
        super().__init__()
        self.gates = {n: threading.Event() for n in self.GATES}
        self.entered = {n: threading.Event() for n in self.GATES}
        for gate in self.gates.values():
            gate.set()

    def close_gate(self, name):
        self.gates[name].clear()

    def open_all(self):
        for gate in self.gates.values():
            gate.set()

    def _wait(self, name):
        self.entered[name].set()
        assert self.gates[name].wait(20), f"gate {name} never opened"

    def start(self):
        self._wait("start")
        super().start()

    def stop_motion(self):
        self._wait("stop_motion")
        super().stop_motion()

    def safe_home(self):
        self._wait("safe_home")
        super().safe_home()

    def health(self):
        if threading.current_thread().name == "supervisor-unholding":
            self._wait("unholding")
        return super().health()


class Station:
    """A second process (tests/controller/operating_station.py) with its own Zenoh session: one
    command per line in, one JSON reply per line out."""

    def __init__(self, endpoint: str, cell_id: str, tls=None):
        args = [sys.executable, "-m", "tests.controller.operating_station", endpoint, cell_id]
        if tls is not None:
            args += [tls.root_ca, tls.certificate, tls.private_key]
        self.proc = subprocess.Popen(args, cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     bufsize=1)
        ready = json.loads(self._line(30))
        assert ready.get("ready"), ready

    def _line(self, timeout_s):
        result = {}
        reader = threading.Thread(target=lambda: result.update(line=self.proc.stdout.readline()), daemon=True)
        reader.start()
        reader.join(timeout_s)
        assert result.get("line"), f"the station process said nothing within {timeout_s} s (rc {self.proc.poll()})"
        return result["line"]

    def send(self, word: str, timeout_s: float = 3.0) -> dict:
        self.proc.stdin.write(f"{word} {timeout_s}\n")
        self.proc.stdin.flush()
        return json.loads(self._line(timeout_s + 10))

    def close(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


__all__ = ["GatedDevices", "Station", "operating_config", "wait_for"]
