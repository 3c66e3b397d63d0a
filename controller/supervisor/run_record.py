"""The run directory: a sequence-numbered event log, the config and software version, and
each phase's outputs, written so that a crash loses nothing that was recorded as done.

    runs/<UTC time>-<id>/
        events.jsonl           one JSON object per line: seq (gap-free from 1), t_mono_ns, t_wall, kind, ...
        config.yaml            the config the run used; version.txt: `git describe`
        phases/<phase>/...     the phase's outputs; done.json is written last, atomically
        report.json, report.md, *.png

Every file is written to a temporary sibling and renamed into place (``os.replace`` is
atomic on POSIX), so a reader sees either the old file or the whole new one. A phase is
done exactly when its ``done.json`` exists, and ``--resume`` trusts nothing else.
"""

import json
import os
import secrets
import subprocess
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from core.errors import CellError

EVENTS = "events.jsonl"
DONE = "done.json"


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (fsynced)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "value") and hasattr(value, "name"):  # enums
        return value.value
    raise TypeError(f"cannot record {type(value).__name__} in JSON")


def to_json(obj) -> str:
    return json.dumps(obj, default=_jsonable, sort_keys=True)


def software_version(repo: Path | None = None) -> str:
    """``git describe --always --dirty`` of the code that runs, or 'unknown' outside a checkout."""
    repo = repo or Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(repo), "describe", "--always", "--dirty", "--tags"],
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return out.stdout.strip() or "unknown"


class RunRecord:
    """One run directory. ``event()`` is thread-safe; seq numbers never repeat or skip."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._seq = self._last_seq()
        self._log = open(self.path / EVENTS, "a", encoding="utf-8")

    @classmethod
    def create(cls, base: Path, *, config_yaml: str, label: str = "") -> "RunRecord":
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        run_id = (label + "-" if label else "") + secrets.token_hex(3)
        path = Path(base) / f"{stamp}-{run_id}"
        path.mkdir(parents=True, exist_ok=False)
        atomic_write(path / "config.yaml", config_yaml.encode())
        atomic_write(path / "version.txt", (software_version() + "\n").encode())
        (path / EVENTS).touch()
        return cls(path)

    @classmethod
    def open(cls, path: Path) -> "RunRecord":
        """An existing run directory, for ``--resume``."""
        path = Path(path)
        if not (path / EVENTS).is_file() or not (path / "config.yaml").is_file():
            raise CellError(f"--resume {path}: not a run directory (no {EVENTS} or config.yaml); "
                            f"give a directory that `cell run` wrote")
        return cls(path)

    def _last_seq(self) -> int:
        last = 0
        log = self.path / EVENTS
        if log.exists():
            for line in log.read_text(encoding="utf-8").splitlines():
                try:
                    last = int(json.loads(line)["seq"])
                except (ValueError, KeyError):
                    break  # a line torn by a crash is the end of the log
        return last

    def event(self, kind: str, **fields) -> int:
        """Append one event; returns its sequence number."""
        with self._lock:
            self._seq += 1
            entry = {"seq": self._seq, "t_mono_ns": time.monotonic_ns(),
                     "t_wall": datetime.now(timezone.utc).isoformat(timespec="milliseconds"), "kind": kind, **fields}
            self._log.write(to_json(entry) + "\n")
            self._log.flush()
            os.fsync(self._log.fileno())
            return self._seq

    def events(self) -> list[dict]:
        with self._lock:
            lines = (self.path / EVENTS).read_text(encoding="utf-8").splitlines()
        out = []
        for line in lines:
            try:
                out.append(json.loads(line))
            except ValueError:
                break
        return out

    def close(self) -> None:
        with self._lock:
            if not self._log.closed:
                self._log.close()

    # -- phase outputs -------------------------------------------------------------------
    def phase_dir(self, phase: str) -> Path:
        return self.path / "phases" / phase

    def write_json(self, phase: str, name: str, obj) -> Path:
        path = self.phase_dir(phase) / name
        atomic_write(path, to_json(obj).encode())
        return path

    def write_array(self, phase: str, name: str, array: np.ndarray) -> Path:
        import io

        buf = io.BytesIO()
        np.save(buf, np.asarray(array), allow_pickle=False)
        path = self.phase_dir(phase) / name
        atomic_write(path, buf.getvalue())
        return path

    def write_log(self, name: str, text: str) -> Path:
        """A diagnostic file under ``logs/`` (tracebacks of defects; child process logs live there too)."""
        path = self.path / "logs" / name
        atomic_write(path, text.encode())
        return path

    def mark_done(self, phase: str, summary: dict) -> None:
        """Record ``phase`` as done: its outputs are already on disk; this file makes it so."""
        atomic_write(self.phase_dir(phase) / DONE, to_json(summary).encode())

    def completed(self, phases) -> list[str]:
        """The leading phases of ``phases`` that are done (a gap ends the list)."""
        done = []
        for phase in phases:
            if not (self.phase_dir(phase) / DONE).is_file():
                break
            done.append(phase)
        return done

    def summary_of(self, phase: str) -> dict:
        return json.loads((self.phase_dir(phase) / DONE).read_text())

    def read_json(self, phase: str, name: str):
        return json.loads((self.phase_dir(phase) / name).read_text())

    def read_array(self, phase: str, name: str) -> np.ndarray:
        return np.load(self.phase_dir(phase) / name, allow_pickle=False)
