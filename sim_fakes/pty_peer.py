"""The device end of a pseudo-terminal, and the one-thread loop of a fake serial device.

A driver opens ``PtyPeer.path`` exactly as it opens ``/dev/ttyUSB0``: the path
is a symlink to the pty's slave side, like udev's ``/dev/serial/by-id`` links,
so ``unplug()`` / ``plug()`` can make the port vanish and come back under the
same name. The peer keeps its own slave descriptor open, so the driver closing
and reopening the port never tears the pty down.

``PtyDevice`` runs a fake's only thread: it waits on the master descriptor
with ``select`` until bytes arrive or the next sample is due (pacing, not
synchronisation), answers commands in ``on_bytes`` and writes ``on_tick``'s
bytes every period. If it falls behind it catches up, so a sample is never
skipped by the fake itself. Writes are non-blocking: a driver that stops
reading makes the fake discard bytes (``overflow_bytes``), never hang.
"""

import os
import pty
import select
import shutil
import tempfile
import threading
import time
import tty

CATCH_UP_MAX = 200  # ticks the loop may owe before it gives up and restarts its clock
TICKS_PER_WAKE = 20  # owed ticks sent in one go before commands are read again


class PtyPeer:
    """One pseudo-terminal; ``path`` is what the driver opens."""

    def __init__(self, name: str = "ttyFAKE", link_path: str | None = None):
        # ``link_path``: where the symlink goes (``cell fake ... --port``); default a fresh temp dir
        self._dir = None if link_path else tempfile.mkdtemp(prefix="cell-pty-")
        self.path = link_path or os.path.join(self._dir, name)
        self.master: int | None = None
        self._slave: int | None = None
        self.overflow_bytes = 0
        self.plug()

    def plug(self) -> None:
        if self.master is not None:
            return
        master, slave = pty.openpty()
        tty.setraw(slave)  # no echo, no line editing: a byte pipe like a USB serial adapter
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        tmp = self.path + ".new"
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, self.path)

    def unplug(self) -> None:
        """The cable is pulled: the driver's next read fails and the path is gone."""
        if self.master is None:
            return
        for fd in (self.master, self._slave):
            os.close(fd)
        self.master = self._slave = None
        if os.path.lexists(self.path):
            os.unlink(self.path)

    def write(self, data: bytes) -> int:
        """Write what fits; the rest is counted in ``overflow_bytes`` and dropped."""
        if self.master is None:
            return 0
        try:
            sent = os.write(self.master, data)
        except BlockingIOError:
            sent = 0
        self.overflow_bytes += len(data) - sent
        return sent

    def read_available(self) -> bytes:
        if self.master is None:
            return b""
        try:
            return os.read(self.master, 65536)
        except (BlockingIOError, OSError):
            return b""

    def close(self) -> None:
        self.unplug()
        if self._dir:
            shutil.rmtree(self._dir, ignore_errors=True)


class PtyDevice:
    """Base of the fake serial devices: one thread, ``on_bytes`` and ``on_tick`` hooks."""

    catch_up = True  # owed ticks are sent late rather than skipped (streams); False: skip them (physics)

    def __init__(self, rate_hz: float, *, name: str, link_path: str | None = None):
        self.peer = PtyPeer(name, link_path)
        self.rate_hz = float(rate_hz)
        self.streaming = True
        self.ticks = 0
        self._lock = threading.RLock()  # held while the loop uses the descriptor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"fake-{name}", daemon=True)

    @property
    def port(self) -> str:
        return self.peer.path

    # hooks
    def on_bytes(self, data: bytes) -> None:
        """Bytes the driver wrote (commands)."""

    def on_tick(self, now_ns: int) -> bytes:
        """Bytes of one sample period (empty: nothing to send)."""
        return b""

    def after_write(self, t_ns: int) -> None:
        """Called after a tick's bytes went out; ``t_ns`` is when the write began."""

    # lifecycle
    def start(self):
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self.peer.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def unplug(self) -> None:
        with self._lock:
            self.peer.unplug()

    def plug(self) -> None:
        with self._lock:
            self.peer.plug()

    def write(self, data: bytes) -> None:
        with self._lock:
            self.peer.write(data)

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            period = 1.0 / self.rate_hz
            wait = max(0.0, next_t - time.monotonic())
            with self._lock:
                fd = self.peer.master
                if fd is not None:
                    try:
                        ready, _, _ = select.select([fd], [], [], min(wait, 0.05))
                    except (OSError, ValueError):
                        ready = []
                    if ready:
                        data = self.peer.read_available()
                        if data:
                            self.on_bytes(data)
            if fd is None:
                self._stop.wait(min(wait, 0.05) or 0.001)  # unplugged: keep time, send nothing
            now = time.monotonic()
            if not self.streaming:
                next_t = now + period
                continue
            if now - next_t > CATCH_UP_MAX * period or (not self.catch_up and now - next_t > period):
                next_t = now
            for _ in range(TICKS_PER_WAKE):  # then back to select: commands are never starved
                if now < next_t or self._stop.is_set():
                    break
                with self._lock:
                    payload = self.on_tick(time.monotonic_ns())
                    if payload and self.peer.master is not None:
                        t_write = time.monotonic_ns()  # before the write: no reader can have the bytes earlier
                        self.peer.write(payload)
                        self.after_write(t_write)
                self.ticks += 1
                next_t += period
