"""Contactile PapillArray (PTS) controller: the PTSCOM 2.0 frame layout and commands as data.

Source: the public PTSCOM 2.0 parser (`papillarray_pts/protocol.py`, the single upstream of
the `contactile-papillarray-ros2` driver's protocol module, which follows Contactile's
PTSCOM_2.0_SPEC) and that driver's serial worker and ROS messages. docs/tactile.md says
which parts are verified against which file and which are not.

    START(4) | packet = INDEX_SIZE(1) | index table | blocks ... | SUM(2) | END(4)

- index table: entries (uint16 block type, offset of INDEX_SIZE bytes); an offset counts
  from the packet's first byte (the index-size byte). The table ends at the first block's
  offset (or at a type 0 / > MAX_BLOCK_TYPE).
- SUM: uint16 sum of every packet byte before it (index-size byte to the last block).
- blocks with per-sensor contents start with uint16 Ns and an Ns-entry offset table
  (INDEX_SIZE bytes each); pillar-level blocks repeat that per sensor with uint16 Np.
All fields little-endian.
"""

import numpy as np

START = bytes.fromhex("55667788")
END = bytes.fromhex("AABBCCDD")

# --- block types (index table) -------------------------------------------------------
BLOCK_HUB = 1  # uint32 packet counter, uint64 timestamp (us)
BLOCK_PILLAR = 3  # resolved pillar data: per pillar ENTRY_PILLAR + Fx,Fy,Fz (N), Dx,Dy,Dz (mm) float32
BLOCK_GLOBAL = 4  # resolved global data: per sensor ENTRY_GLOBAL + Fx,Fy,Fz (N), Tx,Ty,Tz (N mm) float32
BLOCK_PILLAR_SLIP = 5  # per pillar ENTRY_SLIP + int8 slip state + float32 friction estimate
BLOCK_SENSOR_SLIP = 6  # per sensor ENTRY_SLIP + uint8 state + float32 friction, float32 target grip force (N)
BLOCK_RESERVED = 7  # layout undefined in the vendor's v2.0 SDK: kept as its length only
MAX_BLOCK_TYPE = 0x20  # larger "types" end the index table (the public parser's rule)

ENTRY_PILLAR = 0x0002
ENTRY_GLOBAL = 0x0002
ENTRY_SLIP = 0x0001

HUB = np.dtype([("counter", "<u4"), ("t_us", "<u8")])
PILLAR_ENTRY = np.dtype([("type", "<u2"), ("values", "<f4", (6,))])  # 26 bytes
GLOBAL_ENTRY = PILLAR_ENTRY  # same shape: type + Fx, Fy, Fz, Tx, Ty, Tz
PILLAR_SLIP_ENTRY = np.dtype([("type", "<u2"), ("state", "i1"), ("friction", "<f4")])  # 7 bytes
SENSOR_SLIP_ENTRY = np.dtype([("type", "<u2"), ("state", "u1"), ("friction", "<f4"), ("target_grip_n", "<f4")])

# Pillar slip states: 0 UNKNOWN and 3 SLIPPED are named by the ROS driver's SlipState message;
# the meaning of 1 and 2 is not in the public sources (unverified).
SLIP_UNKNOWN = 0
SLIP_SLIPPED = 3
# Sensor slip-detection state: 0 inactive, non-zero active, 2 active with the reference pillar loaded.
SENSOR_SLIP_INACTIVE = 0
SENSOR_SLIP_REFERENCE_LOADED = 2
NO_ESTIMATE = -1.0  # friction / target grip force when the controller has no estimate

INDEX_SIZE = 2  # what the public sources write; the parser accepts 1..MAX_INDEX_SIZE
MAX_INDEX_SIZE = 4
MAX_SENSORS = 4
MAX_PILLARS = 16
MAX_FRAME = 4096  # bytes from start to end marker; a longer stretch without a valid end is not a frame

# Physical range (N) and the margin beyond which a value is not a reading but a fault.
SHEAR_RANGE_N = 4.0
NORMAL_RANGE_N = 15.0
PLAUSIBLE_MARGIN = 1.5
DISPLACEMENT_RANGE_MM = 5.0

# --- commands (ASCII, newline-terminated; verified against the ROS driver's serial worker) --
CMD_BIAS = b"z\n"  # sensor unloaded; takes up to BIAS_MAX_S
CMD_SLIP_ON = b"S\n"
CMD_SLIP_OFF = b"s\n"
RATES_HZ = (100, 250, 500, 1000)
BIAS_MAX_S = 2.0
BIAS_RESIDUAL_N = 0.1  # every pillar force below this after `z`: the bias is done
SERIAL_BAUDRATE = 115200  # the public driver's default (CDC-ACM ignores it)


def rate_command(rate_hz: int) -> bytes:
    """The sample-rate command, e.g. ``f1000\\n``."""
    return b"f%d\n" % rate_hz


def nearest_rate(measured_hz: float) -> int:
    """The available rate closest to a measured one (log scale: the rates are 2-2.5x apart)."""
    return min(RATES_HZ, key=lambda r: abs(np.log(measured_hz / r))) if measured_hz > 0 else 0
