"""Frame sync and decoding of the Contactile controller's binary stream.

``FrameParser.feed(bytes)`` accepts any chunking of the byte stream and returns
the complete, checked frames in it. A frame is accepted only when its start
marker, structure (sensor and pillar counts within bounds), end marker and
checksum all agree; anything else is counted and skipped one byte at a time
until the next start marker, so a corrupt or truncated frame costs that frame
and nothing more.
"""

from dataclasses import dataclass

import numpy as np

from drivers.tactile.contactile import tables as T
from drivers.tactile.reader import FrameCounters

_NEED_MORE = object()
_BAD = object()


@dataclass(frozen=True)
class SensorBlock:
    """One PapillArray sensor in a frame: pillars (n,6) = Fx, Fy, Fz (N), Dx, Dy, Dz (mm)."""

    sensor_id: int
    slip_mask: int
    pillars: np.ndarray


@dataclass(frozen=True)
class ContactileFrame:
    """One decoded controller frame."""

    seq: int
    t_us: int
    rate_hz: int
    status: int
    bias_count: int
    sensors: tuple[SensorBlock, ...]


def payload_checksum(payload: bytes) -> int:
    """uint16 sum of the payload bytes (mod 65536)."""
    return int(np.frombuffer(payload, np.uint8).sum(dtype=np.uint64)) & 0xFFFF


class FrameParser:
    """Streaming parser; counts corrupt frames and skipped bytes in ``counters``."""

    def __init__(self, counters: FrameCounters | None = None):
        self.counters = counters if counters is not None else FrameCounters()
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[ContactileFrame]:
        self._buf += data
        frames = []
        while True:
            start = self._buf.find(T.START)
            if start < 0:
                keep = len(T.START) - 1  # a start marker may be split across reads
                if len(self._buf) > keep:
                    self.counters.garbage_bytes += len(self._buf) - keep
                    del self._buf[:len(self._buf) - keep]
                return frames
            if start:
                self.counters.garbage_bytes += start
                del self._buf[:start]
            result = self._frame_at_head()
            if result is _NEED_MORE:
                return frames
            if result is _BAD:
                self.counters.corrupt += 1
                del self._buf[:1]  # resync: search the next start marker
                continue
            frame, length = result
            frames.append(frame)
            del self._buf[:length]

    def _frame_at_head(self):
        """The frame starting at buffer offset 0, or _NEED_MORE / _BAD."""
        buf = self._buf
        offset = len(T.START)
        if len(buf) < offset + T.HEADER.size:
            return _NEED_MORE
        seq, t_us, rate_hz, n_sensors, status, bias_count = T.HEADER.unpack_from(buf, offset)
        if not 1 <= n_sensors <= T.MAX_SENSORS:
            return _BAD
        offset += T.HEADER.size
        blocks = []
        for _ in range(n_sensors):
            if len(buf) < offset + T.SENSOR_HEADER.size:
                return _NEED_MORE
            sensor_id, n_pillars, slip = T.SENSOR_HEADER.unpack_from(buf, offset)
            if not 1 <= n_pillars <= T.MAX_PILLARS:
                return _BAD
            offset += T.SENSOR_HEADER.size
            blocks.append((sensor_id, n_pillars, slip, offset))
            offset += n_pillars * T.PILLAR.size
        length = offset + T.CHECKSUM.size + len(T.END)
        if len(buf) < length:
            return _NEED_MORE
        if buf[offset + T.CHECKSUM.size:length] != T.END:
            return _BAD
        (checksum,) = T.CHECKSUM.unpack_from(buf, offset)
        if checksum != payload_checksum(bytes(buf[len(T.START):offset])):
            return _BAD
        sensors = tuple(
            SensorBlock(sid, slip, np.frombuffer(bytes(buf[at:at + n * T.PILLAR.size]), "<f4").reshape(n, 6)
                        .astype(np.float64))
            for sid, n, slip, at in blocks
        )
        return ContactileFrame(seq, t_us, rate_hz, status, bias_count, sensors), length
