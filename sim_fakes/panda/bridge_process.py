"""Start the simulated Panda bridge as a separate process on a free loopback port.

Tests and benchmarks use this: the bridge runs as ``cell bridge panda --backend sim``
exactly as an operator would start it, always with a ``--max-seconds`` self-destruct
deadline so that a crashed test run leaves no process behind.
"""

import os
import signal
import socket
import subprocess
import sys
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A Zenoh endpoint on a port that was free a moment ago (Zenoh cannot report the one it bound)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"


def unique_prefix(base: str = "test/panda") -> str:
    """A key prefix no other bridge uses (belt and braces: the sessions are isolated anyway)."""
    return f"{base}/{uuid.uuid4().hex[:8]}"


class SimBridgeProcess:
    """``cell bridge panda --backend sim`` in a child process; a context manager that ends it."""

    def __init__(self, endpoint: str | None = None, *, key_prefix: str | None = None, max_seconds: float = 60.0,
                 log_path: Path | None = None, extra_args: tuple[str, ...] = ()):
        self.endpoint = endpoint or free_tcp_endpoint()
        self.key_prefix = key_prefix or unique_prefix()
        self.max_seconds, self.log_path, self.extra_args = max_seconds, log_path, extra_args
        self.process: subprocess.Popen | None = None

    def start(self) -> "SimBridgeProcess":
        cmd = [sys.executable, "-m", "controller.cli", "bridge", "panda", "--backend", "sim",
               "--endpoint", self.endpoint, "--key-prefix", self.key_prefix,
               "--max-seconds", str(self.max_seconds), *self.extra_args]
        # Logs go to a file (or nowhere): an unread pipe would fill and block the bridge.
        out = open(self.log_path, "ab") if self.log_path else subprocess.DEVNULL
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
        try:
            self.process = subprocess.Popen(cmd, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, env=env)
        finally:
            if out is not subprocess.DEVNULL:
                out.close()
        return self

    def kill(self) -> None:
        """SIGKILL: the bridge dies without any clean-up, as in a crash."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGKILL)
            self.process.wait(timeout=5)

    def terminate(self, timeout_s: float = 5.0) -> int | None:
        """SIGTERM and wait; SIGKILL if it does not exit in time. The exit code."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.process.returncode

    def __enter__(self) -> "SimBridgeProcess":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.terminate()
