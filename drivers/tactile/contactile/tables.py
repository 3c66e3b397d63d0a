"""Contactile PapillArray (PTS) controller: frame layout and commands as data.

From REFERENCE.md: start bytes 55 66 77 88, end bytes AA BB CC DD, the two
bytes before the end a little-endian uint16 sum of the payload bytes, fields
little-endian; per pillar Fx, Fy, Fz (N) and Dx, Dy, Dz (mm) as float32, 9
pillars per sensor; ASCII commands below. The block layout in between is this
project's reading of the manual (unverified on hardware):

    START(4) | HEADER | n_sensors x (SENSOR_HEADER | n_pillars x PILLAR) | SUM(2) | END(4)
    payload = HEADER and the sensor blocks (what the checksum covers)

Pillar axes: x, y shear, z normal with a press positive (the driver's sensor-local
axes, see perception.tactile.normalise).
"""

import struct

START = bytes.fromhex("55667788")
END = bytes.fromhex("AABBCCDD")

# seq: sample counter; t_us: controller clock (us); rate_hz: current sample rate;
# n_sensors: blocks that follow; status: STATUS_* bits; bias_count: completed biases (wraps)
HEADER = struct.Struct("<IIHBBB")
HEADER_FIELDS = ("seq", "t_us", "rate_hz", "n_sensors", "status", "bias_count")
# sensor_id; n_pillars; slip_mask: bit j = pillar j slipping (slip detection on)
SENSOR_HEADER = struct.Struct("<BBH")
PILLAR = struct.Struct("<6f")  # Fx, Fy, Fz (N), Dx, Dy, Dz (mm)
CHECKSUM = struct.Struct("<H")

STATUS_SLIP_DETECTION = 0x01
STATUS_BIASING = 0x02

MAX_SENSORS = 4
MAX_PILLARS = 16
MAX_FRAME = len(START) + HEADER.size + MAX_SENSORS * (SENSOR_HEADER.size + MAX_PILLARS * PILLAR.size) \
    + CHECKSUM.size + len(END)

# Physical range (N) and the margin beyond which a value is not a reading but a fault.
SHEAR_RANGE_N = 4.0
NORMAL_RANGE_N = 15.0
PLAUSIBLE_MARGIN = 1.5
DISPLACEMENT_RANGE_MM = 5.0

# --- commands (ASCII, newline-terminated) -------------------------------------------
CMD_BIAS = b"z\n"  # sensor unloaded; takes up to BIAS_MAX_S
CMD_SLIP_ON = b"S\n"
CMD_SLIP_OFF = b"s\n"
RATES_HZ = (100, 250, 500, 1000)
BIAS_MAX_S = 2.0


def rate_command(rate_hz: int) -> bytes:
    """The sample-rate command, e.g. ``f1000\\n``."""
    return b"f%d\n" % rate_hz


def frame_length(sensor_pillars) -> int:
    """Bytes of a whole frame whose sensors have these pillar counts."""
    blocks = sum(SENSOR_HEADER.size + n * PILLAR.size for n in sensor_pillars)
    return len(START) + HEADER.size + blocks + CHECKSUM.size + len(END)
