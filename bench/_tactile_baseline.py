"""The bare baseline of ``cell bench tactile --baseline``: pyserial reading a 1 kHz pty stream.

The same transport as the Contactile driver (a pty written by a ``PtyDevice``, read with
pyserial's ``read(in_waiting or 1)`` and the same timeout) with nothing else: 32-byte
frames by default (``frame_bytes``: 607 is the Contactile frame, for the drops: a pty holds
20 KiB, 640 ms of 32-byte frames but 33 ms of Contactile ones) (marker, uint32 counter, uint64 ``CLOCK_MONOTONIC`` ns taken just before the write)
and one reader that splits them and timestamps every frame. Latency = the reader's
``time.monotonic_ns()`` after the read - the stamp in the frame; dropped = counter gaps.

It runs *beside* the drivers, over the same window: the writer in its own process at the
fakes' priority, the reader in its own process (its own interpreter lock) at the drivers'
priority. So both sides meet the same machine (CPU load, the fakes, other jobs), and what
the drivers add over this floor is their own cost: decoding, normalising, the subscriber
hand-off, and the other threads of their process.
"""

import multiprocessing as mp
import struct
import time

import numpy as np
import serial

from bench._tactile_peers import set_process_priority
from sim_fakes.pty_peer import PtyDevice

HEADER = struct.Struct("<4sIQ")  # marker, counter, write time; padded to the frame size
FRAME_BYTES = 32
MARKER = b"\xa5\x5a\xc3\x3c"
RATE_HZ = 1000.0
READ_TIMEOUT_S = 0.01  # the Contactile driver's serial read timeout
START_TIMEOUT_S = 30.0


class BareStream(PtyDevice):
    """The device side: one 32-byte frame per period."""

    def __init__(self, rate_hz: float = RATE_HZ, frame_bytes: int = FRAME_BYTES):
        super().__init__(rate_hz, name="bare")
        self.seq, self.padding = 0, bytes(frame_bytes - HEADER.size)

    def on_tick(self, now_ns: int) -> bytes:
        self.seq += 1
        return HEADER.pack(MARKER, self.seq, time.monotonic_ns()) + self.padding


def run_bare_writer(rt_priority: int, frame_bytes: int, conn) -> None:
    """Writer process: stream until told to stop, then report what was sent and lost."""
    scheduling = set_process_priority(rt_priority)
    with BareStream(frame_bytes=frame_bytes) as device:
        conn.send(device.port)
        conn.recv()  # "mark": the window opens
        start_seq, start_overflow = device.seq, device.peer.overflow_bytes
        conn.recv()  # "stop"
        conn.send({"frames_sent": device.seq - start_seq,
                   "overflow_bytes": device.peer.overflow_bytes - start_overflow, "scheduling": scheduling})
    conn.close()


def run_bare_reader(port: str, rt_priority: int, frame_bytes: int, conn) -> None:
    """Reader process: read and timestamp every frame; keep those after "mark", report at "stop"."""
    scheduling = set_process_priority(rt_priority)
    link = serial.Serial(port, timeout=READ_TIMEOUT_S)
    buf, size, n0, garbage = b"", frame_bytes, None, 0
    seqs, latency = [], []
    conn.send("ready")
    try:
        while True:
            buf += link.read(link.in_waiting or 1)
            now = time.monotonic_ns()
            while len(buf) >= size:
                k = buf.find(MARKER)
                if k != 0:
                    skip = len(buf) - len(MARKER) + 1 if k < 0 else k
                    garbage += skip
                    buf = buf[skip:]
                    continue
                _, seq, t_write = HEADER.unpack_from(buf)
                buf = buf[size:]
                seqs.append(seq)
                latency.append(now - t_write)
            if conn.poll():  # "mark" opens the window, "stop" ends it
                if conn.recv() == "stop":
                    break
                n0 = len(seqs)
    finally:
        link.close()
    conn.send({"seqs": seqs[n0 or 0:], "latency_ns": latency[n0 or 0:], "garbage_bytes": garbage,
               "scheduling": scheduling})
    conn.close()


class BareBaseline:
    """Both processes; ``mark()`` opens the window, ``stop()`` closes it and returns the figures."""

    def __init__(self, rt_priority: int, peer_rt_priority: int, frame_bytes: int = FRAME_BYTES):
        if not HEADER.size <= frame_bytes <= 4096:
            raise ValueError(f"baseline frame size {frame_bytes} bytes: use {HEADER.size}..4096 "
                             f"(32 is the issue's bare reader, 607 the Contactile frame)")
        self.rt_priority, self.peer_rt_priority, self.frame_bytes = rt_priority, peer_rt_priority, frame_bytes
        self._ctx = mp.get_context("spawn")
        self._procs = []

    def _spawn(self, target, *args):
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=target, args=(*args, child), name=target.__name__, daemon=True)
        proc.start()
        self._procs.append(proc)
        if not parent.poll(START_TIMEOUT_S):
            raise RuntimeError(f"{target.__name__} did not start within {START_TIMEOUT_S:.0f} s")
        return parent, parent.recv()

    def __enter__(self):
        try:
            self._writer, port = self._spawn(run_bare_writer, self.peer_rt_priority, self.frame_bytes)
            self._reader, _ = self._spawn(run_bare_reader, port, self.rt_priority, self.frame_bytes)
        except BaseException:
            self.__exit__()
            raise
        return self

    def mark(self) -> None:
        self._reader.send("mark")
        self._writer.send("mark")

    def stop(self) -> dict:
        self._reader.send("stop")  # before the writer closes the pty
        read = self._reader.recv() if self._reader.poll(10) else {"seqs": [], "latency_ns": []}
        self._writer.send("stop")
        written = self._writer.recv() if self._writer.poll(10) else {}
        seqs = np.asarray(read["seqs"], np.int64)
        gaps = np.diff(seqs) - 1 if seqs.size > 1 else np.zeros(0)
        return {"transport": "pty/pyserial", "rate_hz": RATE_HZ, "frame_bytes": self.frame_bytes, "frames": int(seqs.size),
                "latency_write_to_read": _stats(np.asarray(read["latency_ns"], float) / 1e6),
                "dropped": int(gaps[gaps > 0].sum()), "garbage_bytes": read.get("garbage_bytes"),
                "fake_overflow_bytes": written.get("overflow_bytes"), "frames_sent": written.get("frames_sent"),
                "reader_scheduling": read.get("scheduling"), "peer_scheduling": written.get("scheduling")}

    def __exit__(self, *exc) -> None:
        for proc in self._procs:
            proc.join(5)
            if proc.is_alive():
                proc.terminate()


def _stats(values_ms: np.ndarray) -> dict:
    if not values_ms.size:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None}
    p50, p99 = np.percentile(values_ms, [50, 99])
    return {"p50_ms": round(float(p50), 3), "p99_ms": round(float(p99), 3), "max_ms": round(float(values_ms.max()), 3)}
