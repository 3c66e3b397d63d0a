"""Fake XELA uSkin boards: slcan over a pty and frames on a python-can virtual bus
(the fake xela_server is in ``sim_fakes.tactile.xela_server``).

All three encode the same signal: per taxel and axis, raw counts = rest offset
(near 0x8000, different per taxel) + force along the taxel's axes x
``counts_per_n`` + noise, clipped to 16 bits. Forces come from a force source
in the finger frame (``SimTactileSensor.contact_forces`` or a scripted press).
The CAN layout (start frame 0x200|board with [7, 0]; taxel i on 0x710+i, x, y,
z big-endian in bytes 1..6; byte 1 >= 250 invalid) is written out here on its
own, as a board's firmware would, not taken from the driver.

``inject(kind)`` corrupts the next sample. CAN kinds: invalid (a taxel frame
marked invalid), bad_line (an slcan line with non-hex digits), garbage
(non-ASCII bytes between lines), drop_taxel (one taxel frame lost).
"""

import threading
import time
from collections import deque
from typing import Callable

import can
import numpy as np

from config.schema import TactileSensorConfig
from perception.tactile.normalise import finger_to_sensor, taxel_rotations
from sim_fakes.tactile.force_sources import ForceSource
from sim_fakes.pty_peer import PtyDevice

START_ID_BASE, TAXEL_ID_BASE, INVALID_BYTE = 0x200, 0x710, 0xFA
CAN_FAULTS = ("invalid", "bad_line", "garbage", "drop_taxel")


class XelaSignal:
    """Raw counts (N,3) of one array from a force source; seeded offsets and noise."""

    def __init__(self, config: TactileSensorConfig, source: ForceSource, *, noise_counts: float = 2.0, seed: int = 0):
        self.config, self.source, self.noise = config, source, noise_counts
        self.rotations = taxel_rotations(config)
        self.count = len(self.rotations)
        self._rng = np.random.default_rng(seed)
        self.rest = 0x8000 + self._rng.integers(-400, 400, (self.count, 3))
        self.scale = np.asarray(config.counts_per_n, float)
        self.last_forces = np.zeros((self.count, 3))

    def counts(self) -> np.ndarray:
        self.last_forces = np.asarray(self.source(), float)
        local = finger_to_sensor(self.rotations, self.last_forces)
        raw = self.rest + local * self.scale + self._rng.normal(0, self.noise, local.shape)
        return np.clip(np.rint(raw), 0, 0xFFFF).astype(int)

    def rng(self) -> np.random.Generator:
        return self._rng


def taxel_payload(xyz, counter: int) -> bytes:
    """8 data bytes of one taxel frame: counter, x, y, z (big-endian), pad."""
    x, y, z = (int(v) for v in xyz)
    return bytes([counter & 0xFF]) + x.to_bytes(2, "big") + y.to_bytes(2, "big") + z.to_bytes(2, "big") + b"\0"


class _Faults:
    def __init__(self, allowed):
        self.allowed, self._queue = allowed, deque()

    def add(self, kind: str, count: int) -> None:
        if kind not in self.allowed:
            raise ValueError(f"unknown fault {kind!r}; one of {self.allowed}")
        self._queue.extend([kind] * count)

    def next(self) -> str | None:
        return self._queue.popleft() if self._queue else None


class FakeXelaSlcan(PtyDevice):
    """A XELA board behind an slcan USB adapter; ``port`` is the tty the driver opens.

    ``wire_paced`` (default) releases each taxel line when its CAN frame would
    have crossed the bus (``FRAME_BITS`` at ``can_bitrate``: ~5 ms for 46 frames
    at 1 Mbit/s), as a real adapter forwards frames; otherwise a sample's lines
    leave in one burst. ``on_emit(seq, t_ns, forces)`` fires when a sample's last
    line has been written.
    """

    FRAME_BITS = 125  # an 8-byte standard frame with stuffing and inter-frame space

    def __init__(self, config: TactileSensorConfig, source: ForceSource, *, seed: int = 0, wire_paced: bool = True,
                 on_emit: Callable[[int, int, np.ndarray], None] | None = None, link_path: str | None = None):
        super().__init__(max(config.rate_hz, 2000.0) if wire_paced else config.rate_hz, name=f"xela-{config.name}",
                         link_path=link_path)
        self.signal = XelaSignal(config, source, seed=seed)
        self.board, self.on_emit = config.xela_board_id, on_emit
        self.period_ns = int(1e9 / config.rate_hz)
        self.frame_ns = int(self.FRAME_BITS * 1e9 / config.can_bitrate) if wire_paced else 0
        self.streaming = False  # until the host sends the start frame
        self.channel_open = False
        self.seq = 0
        self.host_lines: list[bytes] = []
        self._line = b""
        self._faults = _Faults(CAN_FAULTS)
        self._next_sample_ns = 0
        self._queue: deque[tuple[int, bytes, tuple | None]] = deque()  # (due ns, line, completed sample)
        self._completed: tuple | None = None

    def inject(self, kind: str, count: int = 1) -> None:
        self._faults.add(kind, count)

    def on_bytes(self, data: bytes) -> None:
        self._line += data
        *lines, self._line = self._line.split(b"\r")
        for line in lines:
            self.host_lines.append(line)
            self.peer.write(self._answer(line))

    def _answer(self, line: bytes) -> bytes:
        if line in (b"O", b"L"):
            self.channel_open = True
        elif line == b"C":
            self.channel_open = False
        elif line[:1] == b"t" and len(line) >= 5:
            try:
                can_id, dlc = int(line[1:4], 16), int(line[4:5])
                data = bytes.fromhex(line[5:5 + 2 * dlc].decode())
            except ValueError:
                return b"\a"
            if can_id == START_ID_BASE | self.board and data[:2] == b"\x07\x00":
                self.streaming = True
            return b"z\r"
        elif line and line[:1] not in (b"S", b"s", b"V", b"N"):
            return b"\a"
        return b"\r"

    def _sample_lines(self) -> list[bytes]:
        counts = self.signal.counts()
        self.seq += 1
        fault = self._faults.next()
        victim = int(self.signal.rng().integers(0, self.signal.count))
        lines = []
        for i, xyz in enumerate(counts):
            payload = taxel_payload(xyz, self.seq)
            if i == victim and fault == "invalid":
                payload = payload[:1] + bytes([INVALID_BYTE]) + payload[2:]
            if i == victim and fault == "drop_taxel":
                continue
            line = b"t%03X%d%s\r" % (TAXEL_ID_BASE + i, len(payload), payload.hex().upper().encode())
            if i == victim and fault == "bad_line":
                line = line[:6] + b"G" + line[7:]
            if i == victim and fault == "garbage":
                line = bytes([0xFF, 0xFE, 0x80]) + line
            lines.append(line)
        return lines

    def on_tick(self, now_ns: int) -> bytes:
        if not self.channel_open:
            self._queue.clear()
            return b""
        if now_ns >= self._next_sample_ns:
            self._next_sample_ns = max(self._next_sample_ns + self.period_ns, now_ns - self.period_ns)
            lines = self._sample_lines()
            done = (self.seq, self.signal.last_forces)
            for k, line in enumerate(lines):
                self._queue.append((now_ns + (k + 1) * self.frame_ns, line, done if k == len(lines) - 1 else None))
        out = []
        while self._queue and self._queue[0][0] <= now_ns:
            _, line, done = self._queue.popleft()
            out.append(line)
            self._completed = done or self._completed
        return b"".join(out)

    def after_write(self, t_ns: int) -> None:
        done, self._completed = self._completed, None
        if done is not None and self.on_emit is not None:
            self.on_emit(done[0], t_ns, done[1])


class FakeXelaVirtual:
    """A XELA board on a python-can ``virtual`` bus (same process, channel name shared)."""

    def __init__(self, config: TactileSensorConfig, source: ForceSource, channel: str, *, seed: int = 0):
        self.signal = XelaSignal(config, source, seed=seed)
        self.board, self.period_s = config.xela_board_id, 1.0 / config.rate_hz
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.streaming = False
        self.seq = 0
        self._faults = _Faults(("invalid", "drop_taxel"))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fake-xela-virtual", daemon=True)

    def inject(self, kind: str, count: int = 1) -> None:
        self._faults.add(kind, count)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.bus.shutdown()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=max(0.0, min(next_t - time.monotonic(), 0.05)))
            if msg is not None and msg.arbitration_id == START_ID_BASE | self.board and bytes(msg.data[:2]) == b"\x07\x00":
                self.streaming = True
            if time.monotonic() >= next_t:
                next_t += self.period_s
                if self.streaming:
                    self._send_sample()

    def _send_sample(self) -> None:
        self.seq += 1
        fault = self._faults.next()
        for i, xyz in enumerate(self.signal.counts()):
            payload = taxel_payload(xyz, self.seq)
            if fault == "drop_taxel" and i == 3:
                continue
            if fault == "invalid" and i == 3:
                payload = payload[:1] + bytes([INVALID_BYTE]) + payload[2:]
            self.bus.send(can.Message(arbitration_id=TAXEL_ID_BASE + i, data=payload, is_extended_id=False))
