"""Start, drive and stop a fake UR controller process (tests, benchmarks, demos).

The process exits by itself: ``--lifetime-s`` and ``--exit-with-parent`` are always
passed, and ``stop()`` sends SIGTERM, then SIGKILL after a grace period.
Waiting is by polling the fault port's ``state`` against a deadline, never by sleeping
a guessed time.
"""

import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sim_fakes.ur5.controller import FAULT_PORT

REPO_ROOT = Path(__file__).resolve().parents[2]


class FakeURProcess:
    """One ``python -m sim_fakes.ur5.controller`` bound to ``host`` (127.0.0.N)."""

    def __init__(self, host: str, *, lifetime_s: float = 120.0, pstop_unlock_delay_s: float = 0.2,
                 mute: bool = False, rt_priority: int = 0, fault_port: int = FAULT_PORT, model: str = "ur5e",
                 local_mode: bool = False, world_seed: int | None = None, external_contact: bool = False,
                 pstop_force_n: float | None = None, time_scale: float = 1.0, q0=None,
                 force_error: tuple[float, float, int] | None = None):
        self.host, self.fault_port = host, fault_port
        self.args = ["--host", host, "--model", model, "--fault-port", str(fault_port), "--lifetime-s", str(lifetime_s),
                     "--pstop-unlock-delay-s", str(pstop_unlock_delay_s), "--exit-with-parent"]
        if mute:
            self.args.append("--mute")
        if local_mode:
            self.args.append("--local-mode")
        if rt_priority:
            self.args += ["--rt-priority", str(rt_priority)]
        if world_seed is not None:  # the arm meets the simulated cell of this seed
            self.args += ["--world-seed", str(world_seed)]
        if external_contact:  # the arm meets a world mirrored elsewhere, which sends `force`
            self.args.append("--external-contact")
            if pstop_force_n is not None:
                self.args += ["--pstop-force-n", str(pstop_force_n)]
        if time_scale != 1.0:
            self.args += ["--time-scale", str(time_scale)]
        if force_error is not None:  # (noise N, offset N, seed) of actual_TCP_force
            noise, offset, seed = force_error
            self.args += ["--force-noise-n", repr(float(noise)), "--force-offset-n", repr(float(offset)),
                          "--force-seed", str(int(seed))]
        if q0 is not None:  # a restarted controller: the arm is where it stopped
            self.args += ["--q0", *(repr(float(v)) for v in q0)]
        self.proc: subprocess.Popen | None = None
        self.log_path = Path(tempfile.gettempdir()) / f"fake_ur_{host}_{os.getpid()}.log"

    def start(self, timeout_s: float = 15.0) -> "FakeURProcess":
        """Spawn the process and wait for its ``ready`` line."""
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
        log = open(self.log_path, "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "sim_fakes.ur5.controller", *self.args],
                                     stdout=subprocess.PIPE, stderr=log, cwd=REPO_ROOT, env=env)
        log.close()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.1)
            if ready:
                line = self.proc.stdout.readline().decode().strip()
                if line == "ready":
                    return self
                if not line and self.proc.poll() is not None:
                    break
        self.stop()
        raise RuntimeError(f"fake UR controller on {self.host} did not start within {timeout_s} s; "
                           f"see {self.log_path}: {self.log_tail()}")

    def command(self, line: str, timeout_s: float = 2.0) -> str:
        """One fault-port request, e.g. ``drop 0.5``; returns the reply line."""
        with socket.create_connection((self.host, self.fault_port), timeout=timeout_s) as s:
            s.sendall(line.encode() + b"\n")
            reply = b""
            while not reply.endswith(b"\n"):
                chunk = s.recv(65536)
                if not chunk:
                    break
                reply += chunk
        text = reply.decode().strip()
        if text.startswith("error"):
            raise RuntimeError(f"fake UR controller refused {line!r}: {text}")
        return text

    def state(self) -> dict:
        return json.loads(self.command("state"))

    def force_link(self, timeout_s: float = 0.5) -> "ForceLink":
        """A kept-open fault-port connection that sends the arm's contact force (``--external-contact``)."""
        return ForceLink(self.host, self.fault_port, timeout_s)

    def wait_for(self, predicate, timeout_s: float, what: str) -> dict:
        """Poll ``state`` until ``predicate(state)`` holds; AssertionError naming ``what`` on timeout."""
        deadline = time.monotonic() + timeout_s
        state = self.state()
        while not predicate(state):
            if time.monotonic() > deadline:
                raise AssertionError(f"fake UR controller: {what} not reached within {timeout_s} s; last state "
                                     f"{ {k: state[k] for k in ('motion', 'safety_mode', 'runtime_state', 'events')} }")
            select.select([], [], [], 0.005)  # pace the polling, not a synchronisation
            state = self.state()
        return state

    def log_tail(self, n: int = 2000) -> str:
        try:
            return self.log_path.read_text()[-n:]
        except OSError:
            return ""

    def stop(self, timeout_s: float = 3.0) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout_s)
        if self.proc.stdout:
            self.proc.stdout.close()
        self.proc = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


class ForceLink:
    """Sends ``force FX FY FZ`` (N, the arm's base frame) when it changed by more than
    ``resolution_n`` or every ``refresh_s``: the world that judges contact lives in the
    mirroring process, the protective stop in the fake controller, as on the real arm."""

    def __init__(self, host: str, port: int, timeout_s: float = 0.5, *, resolution_n: float = 0.5,
                 refresh_s: float = 0.1):
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.resolution_n, self.refresh_s = resolution_n, refresh_s
        self._last, self._last_t = None, 0.0
        self._rx = b""

    def __call__(self, force_base) -> None:
        now = time.monotonic()
        f = [float(x) for x in force_base]
        if self._last is not None and now - self._last_t < self.refresh_s and \
                max(abs(a - b) for a, b in zip(f, self._last)) < self.resolution_n:
            return
        self.sock.sendall(f"force {f[0]:.3f} {f[1]:.3f} {f[2]:.3f}\n".encode())
        while b"\n" not in self._rx:  # one reply line per request (socket timeout bounds the wait)
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("fake UR controller closed the force link")
            self._rx += chunk
        line, self._rx = self._rx.split(b"\n", 1)
        if not line.startswith(b"ok"):
            raise RuntimeError(f"fake UR controller refused the contact force: {line.decode()}")
        self._last, self._last_t = f, now

    def close(self) -> None:
        self.sock.close()
