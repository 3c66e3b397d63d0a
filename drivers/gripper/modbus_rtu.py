"""Modbus RTU framing: CRC-16/MODBUS and the two request/response shapes the gripper uses.

The Robotiq driver talks through pymodbus, which frames its own requests; these
functions exist to check its bytes against the known frames, to decode status
registers, and for the raw-pyserial latency comparison in ``bench.tactile``.
CRC-16/MODBUS: polynomial 0xA001 (reflected 0x8005), initial value 0xFFFF,
appended low byte first.
"""

import struct


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
        table.append(crc)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """CRC-16/MODBUS of ``data``."""
    crc = 0xFFFF
    for byte in data:
        crc = (crc >> 8) ^ _TABLE[(crc ^ byte) & 0xFF]
    return crc


def with_crc(body: bytes) -> bytes:
    """``body`` with its CRC appended low byte first."""
    return body + struct.pack("<H", crc16(body))


def crc_ok(frame: bytes) -> bool:
    """True when the last two bytes are the CRC of the rest."""
    return len(frame) >= 4 and struct.unpack("<H", frame[-2:])[0] == crc16(frame[:-2])


def read_request(slave: int, function: int, address: int, count: int) -> bytes:
    """FC03/FC04 request: slave, function, address, count."""
    return with_crc(struct.pack(">BBHH", slave, function, address, count))


def write_request(slave: int, address: int, values: list[int]) -> bytes:
    """FC16 request: slave, 0x10, address, count, byte count, values (big-endian uint16)."""
    body = struct.pack(">BBHHB", slave, 0x10, address, len(values), 2 * len(values))
    return with_crc(body + b"".join(struct.pack(">H", v) for v in values))


def read_response_length(count: int) -> int:
    """Bytes of a normal FC03/FC04 response carrying ``count`` registers."""
    return 5 + 2 * count


def parse_read_response(frame: bytes, slave: int, function: int, count: int) -> list[int] | None:
    """Registers of a well-formed FC03/FC04 response, or None (bad CRC, shape or exception)."""
    if len(frame) != read_response_length(count) or not crc_ok(frame):
        return None
    if frame[0] != slave or frame[1] != function or frame[2] != 2 * count:
        return None
    return list(struct.unpack(f">{count}H", frame[3:3 + 2 * count]))


def registers_to_bytes(registers: list[int]) -> bytes:
    """Register values (uint16) to their bytes, high byte first."""
    return b"".join(struct.pack(">H", r & 0xFFFF) for r in registers)


def bytes_to_registers(data: bytes) -> list[int]:
    """Bytes (even count) to register values, high byte first."""
    return list(struct.unpack(f">{len(data) // 2}H", data[: len(data) // 2 * 2]))
