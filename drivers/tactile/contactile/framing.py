"""Frame sync and decoding of the Contactile controller's PTSCOM 2.0 byte stream.

``FrameParser.feed(bytes)`` accepts any chunking of the stream and returns the
complete, checked frames in it. A PTSCOM 2.0 frame carries no length, so a frame
is the bytes from a start marker to an end marker whose preceding uint16 matches
the sum of the packet bytes (a float may contain the end marker by chance: later
end markers are tried, up to ``MAX_FRAME``). A frame is accepted only when that
checksum and the packet's structure (index table, block bounds, entry types,
sensor and pillar counts) agree; anything else is counted and skipped one byte
at a time until the next start marker, so a corrupt or truncated frame costs
that frame and nothing more.

The controller sends the same structure in every frame (the index table, the counts and
offset tables, the entry types) until a command changes it (slip detection on/off).
``FrameParser`` keeps the layout of the last frame it decoded, ``PacketLayout``: the bytes
that are structure and where the values lie. A packet of the same length whose structure
bytes are identical is read straight from those places, skipping the walk through the
tables (71 -> 44 us a frame here, timeit); any difference falls back to the full decoder. The
checksum is checked first either way, and no value byte can make the full decoder refuse a
packet, so both give the same frame.
"""

from dataclasses import dataclass

import numpy as np

from drivers.tactile.contactile import tables as T
from drivers.tactile.reader import FrameCounters

_NEED_MORE = object()
_BAD = object()


class MalformedPacket(ValueError):
    """The packet's checksum matched but its structure does not hold together."""


@dataclass(frozen=True)
class SensorSlip:
    """A sensor's slip-detection block (type 6): state, friction estimate, target grip force (N)."""

    active: bool
    reference_loaded: bool
    friction_estimate: float
    target_grip_force_n: float


@dataclass(frozen=True)
class SensorBlock:
    """One PapillArray sensor in a frame.

    ``pillars`` (n,6) = Fx, Fy, Fz (N), Dx, Dy, Dz (mm); ``global_ft`` (6,) = Fx, Fy, Fz (N),
    Tx, Ty, Tz (N mm) or None; ``slip_states`` (n,) int8 and ``friction`` (n,) from block 5,
    ``slip`` from block 6, None where the frame has no such block.
    """

    pillars: np.ndarray
    global_ft: np.ndarray | None = None
    slip_states: np.ndarray | None = None
    friction: np.ndarray | None = None
    slip: SensorSlip | None = None


@dataclass(frozen=True)
class ContactileFrame:
    """One decoded packet: the hub's packet counter and timestamp (us, controller clock)."""

    seq: int
    t_us: int
    sensors: tuple[SensorBlock, ...]
    other_blocks: tuple[int, ...] = ()  # block types present but not decoded (e.g. 7)


def payload_checksum(packet: bytes) -> int:
    """uint16 sum of the packet bytes (index-size byte to the last block), mod 65536."""
    return int(np.frombuffer(packet, np.uint8).sum(dtype=np.uint64)) & 0xFFFF


class PacketLayout:
    """Where a packet's values lie, and the bytes that must match for another packet to share it."""

    def __init__(self, length: int, reads: list, structure: bytes):
        self.length, self.reads = length, reads  # reads: (role, sensor, offset, dtype, count)
        mask = np.ones(length, bool)
        for _, _, at, dtype, count in reads:
            for name in dtype.names:
                if name != "type":
                    first = at + dtype.fields[name][1]
                    size = dtype.fields[name][0].itemsize
                    for k in range(count):
                        mask[first + k * dtype.itemsize:first + k * dtype.itemsize + size] = False
        self._index = np.flatnonzero(mask)
        self._expected = np.frombuffer(structure, np.uint8)[self._index].copy()
        self.n_sensors = 1 + max(k for role, k, *_ in reads if role == T.BLOCK_PILLAR)
        self.other_blocks: tuple[int, ...] = ()

    def matches(self, packet: bytes) -> bool:
        return len(packet) == self.length and np.array_equal(np.frombuffer(packet, np.uint8)[self._index],
                                                             self._expected)

    def decode(self, packet: bytes) -> ContactileFrame:
        """The frame, read at this layout's places (call only when ``matches``)."""
        seq = t_us = 0
        parts: dict = {}
        for role, k, at, dtype, count in self.reads:
            entries = np.frombuffer(packet, dtype, count, at)
            if role == T.BLOCK_HUB:
                seq, t_us = int(entries[0]["counter"]), int(entries[0]["t_us"])
            else:
                parts[role, k] = entries
        sensors = tuple(_sensor_block(parts.get((T.BLOCK_PILLAR, k)), parts.get((T.BLOCK_GLOBAL, k)),
                                      parts.get((T.BLOCK_PILLAR_SLIP, k)), parts.get((T.BLOCK_SENSOR_SLIP, k)))
                        for k in range(self.n_sensors))
        return ContactileFrame(seq, t_us, sensors, self.other_blocks)


class FrameParser:
    """Streaming parser; counts corrupt frames and skipped bytes in ``counters``."""

    def __init__(self, counters: FrameCounters | None = None):
        self.counters = counters if counters is not None else FrameCounters()
        self._buf = bytearray()
        self._layout: PacketLayout | None = None
        self.fast_decodes = 0  # frames read through the cached layout (the rest: the full decoder)

    def _decode(self, packet: bytes) -> ContactileFrame:
        layout = self._layout
        if layout is not None and layout.matches(packet):
            self.fast_decodes += 1
            return layout.decode(packet)
        reads: list = []
        frame = decode_packet(packet, reads)
        self._layout = PacketLayout(len(packet), reads, packet)
        self._layout.other_blocks = frame.other_blocks
        return frame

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
                self.counters.reject()
                del self._buf[:1]  # resync: search the next start marker
                continue
            frame, length = result
            frames.append(frame)
            del self._buf[:length]

    def _frame_at_head(self):
        """The frame starting at buffer offset 0, or _NEED_MORE / _BAD."""
        buf, head = self._buf, len(T.START)
        end = buf.find(T.END, head + 3)
        while end >= 0 and end <= T.MAX_FRAME:
            packet = bytes(buf[head:end - 2])
            if payload_checksum(packet) == int.from_bytes(buf[end - 2:end], "little"):
                try:
                    return self._decode(packet), end + len(T.END)
                except MalformedPacket:
                    return _BAD
            end = buf.find(T.END, end + 1)
        if len(buf) > T.MAX_FRAME or self._next_frame_complete():
            return _BAD
        return _NEED_MORE

    def _next_frame_complete(self) -> bool:
        """A later start marker already has an end marker after it: the head was cut short."""
        nxt = self._buf.find(T.START, 1)
        return nxt > 0 and self._buf.find(T.END, nxt + len(T.START)) > 0


# --- packet decoding -------------------------------------------------------------------

def decode_packet(packet: bytes, reads: list | None = None) -> ContactileFrame:
    """Decode one packet (the bytes between the start marker and the checksum).

    ``reads``, when given, receives each array the frame was read from, as
    (block type, sensor, offset, dtype, count): what ``PacketLayout`` needs."""
    log = reads if reads is not None else []
    try:
        index_size = packet[0]
        if not 1 <= index_size <= T.MAX_INDEX_SIZE:
            raise MalformedPacket(f"index size {index_size}")
        offsets = _index_table(packet, index_size)
        if T.BLOCK_PILLAR not in offsets:
            raise MalformedPacket("no pillar block")
        seq = t_us = 0
        if T.BLOCK_HUB in offsets:
            hub = np.frombuffer(packet, T.HUB, 1, offsets[T.BLOCK_HUB])[0]
            seq, t_us = int(hub["counter"]), int(hub["t_us"])
            log.append((T.BLOCK_HUB, 0, offsets[T.BLOCK_HUB], T.HUB, 1))
        pillars = _per_pillar(packet, offsets[T.BLOCK_PILLAR], index_size, T.PILLAR_ENTRY, T.ENTRY_PILLAR,
                              log, T.BLOCK_PILLAR)
        n = [len(p) for p in pillars]
        globals_ = _optional(offsets, T.BLOCK_GLOBAL, lambda at: _per_sensor(
            packet, at, index_size, T.GLOBAL_ENTRY, T.ENTRY_GLOBAL, log, T.BLOCK_GLOBAL), n, per_pillar=False)
        pillar_slip = _optional(offsets, T.BLOCK_PILLAR_SLIP, lambda at: _per_pillar(
            packet, at, index_size, T.PILLAR_SLIP_ENTRY, T.ENTRY_SLIP, log, T.BLOCK_PILLAR_SLIP), n,
            per_pillar=True)
        sensor_slip = _optional(offsets, T.BLOCK_SENSOR_SLIP, lambda at: _per_sensor(
            packet, at, index_size, T.SENSOR_SLIP_ENTRY, T.ENTRY_SLIP, log, T.BLOCK_SENSOR_SLIP), n,
            per_pillar=False)
    except (ValueError, IndexError) as exc:  # numpy reading past the packet's end
        raise MalformedPacket(str(exc)) from exc
    sensors = tuple(_sensor_block(pillars[k], None if globals_ is None else globals_[k:k + 1],
                                  None if pillar_slip is None else pillar_slip[k],
                                  None if sensor_slip is None else sensor_slip[k:k + 1])
                    for k in range(len(pillars)))
    decoded = {T.BLOCK_HUB, T.BLOCK_PILLAR, T.BLOCK_GLOBAL, T.BLOCK_PILLAR_SLIP, T.BLOCK_SENSOR_SLIP}
    return ContactileFrame(seq, t_us, sensors, tuple(sorted(set(offsets) - decoded)))


def _index_table(packet: bytes, index_size: int) -> dict[int, int]:
    """{block type: offset}; the table ends where the first block begins."""
    offsets, pos, first_block = {}, 1, len(packet)
    while pos + 2 + index_size <= len(packet) and pos < first_block:
        block_type = int.from_bytes(packet[pos:pos + 2], "little")
        if block_type == 0 or block_type > T.MAX_BLOCK_TYPE:
            break
        offset = int.from_bytes(packet[pos + 2:pos + 2 + index_size], "little")
        if not pos + 2 + index_size <= offset < len(packet) or block_type in offsets:
            raise MalformedPacket(f"block {block_type} at offset {offset}")
        offsets[block_type] = offset
        first_block = min(first_block, offset)
        pos += 2 + index_size
    return offsets


def _count(packet: bytes, at: int, limit: int, what: str) -> int:
    n = int.from_bytes(packet[at:at + 2], "little")
    if not 1 <= n <= limit or at + 2 > len(packet):
        raise MalformedPacket(f"{n} {what}")
    return n


def _entries(packet: bytes, at: int, n: int, dtype: np.dtype, entry_type: int) -> np.ndarray:
    entries = np.frombuffer(packet, dtype, n, at)
    if (entries["type"] != entry_type).any():
        raise MalformedPacket(f"entry type {entries['type'].tolist()} (expected {entry_type})")
    return entries


def _per_sensor(packet: bytes, at: int, index_size: int, dtype: np.dtype, entry_type: int, log: list,
                block: int) -> np.ndarray:
    """A block with one entry per sensor, read in order after its offset table (as the public parser)."""
    n_sensors = _count(packet, at, T.MAX_SENSORS, "sensors")
    first = at + 2 + n_sensors * index_size
    entries = _entries(packet, first, n_sensors, dtype, entry_type)
    log.extend((block, k, first + k * dtype.itemsize, dtype, 1) for k in range(n_sensors))
    return entries


def _per_pillar(packet: bytes, at: int, index_size: int, dtype: np.dtype, entry_type: int, log: list,
                block: int) -> list[np.ndarray]:
    """A block with per-sensor pillar lists, each after its own count and offset table."""
    n_sensors = _count(packet, at, T.MAX_SENSORS, "sensors")
    at += 2 + n_sensors * index_size
    sensors = []
    for k in range(n_sensors):
        n_pillars = _count(packet, at, T.MAX_PILLARS, "pillars")
        at += 2 + n_pillars * index_size
        sensors.append(_entries(packet, at, n_pillars, dtype, entry_type))
        log.append((block, k, at, dtype, n_pillars))
        at += n_pillars * dtype.itemsize
    return sensors


def _optional(offsets, block_type, read, pillar_counts, *, per_pillar: bool):
    """Decode an optional block and check it describes the same sensors (and pillars)."""
    if block_type not in offsets:
        return None
    block = read(offsets[block_type])
    counts = [len(b) for b in block] if per_pillar else [1] * len(block)
    if counts != (pillar_counts if per_pillar else [1] * len(pillar_counts)):
        raise MalformedPacket(f"block {block_type} describes {counts}, pillars {pillar_counts}")
    return block


def _sensor_block(pillars, global_ft, pillar_slip, sensor_slip) -> SensorBlock:
    """One sensor's block from its entry arrays (``global_ft``, ``sensor_slip``: one entry or None)."""
    return SensorBlock(
        pillars["values"].astype(np.float64),
        None if global_ft is None else global_ft[0]["values"].astype(np.float64),
        None if pillar_slip is None else pillar_slip["state"].copy(),
        None if pillar_slip is None else pillar_slip["friction"].astype(np.float64),
        None if sensor_slip is None else _sensor_slip(sensor_slip[0]))


def _sensor_slip(entry) -> SensorSlip:
    state = int(entry["state"])
    return SensorSlip(state != T.SENSOR_SLIP_INACTIVE, state == T.SENSOR_SLIP_REFERENCE_LOADED,
                      float(entry["friction"]), float(entry["target_grip_n"]))
