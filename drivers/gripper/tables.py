"""Robotiq 2F-85/2F-140 Modbus RTU register map, bit fields and fault codes, as data.

Command (output) registers start at 1000 (0x03E8), written with FC16; status
(input) registers start at 2000 (0x07D0), read with FC03 (FC04 also answers).
Each register holds two bytes, high byte first, so the six command bytes are:

    byte 0 ACTION  (rACT bit0, rGTO bit3, rATR bit4, rARD bit5)
    byte 1, 2      reserved
    byte 3 rPR     requested position, 0 = open .. 255 = closed
    byte 4 rSP     speed, 0 = slowest .. 255 = fastest
    byte 5 rFR     force, 0 = weakest .. 255 = strongest

and the six status bytes:

    byte 0 STATUS  (gACT bit0, gGTO bit3, gSTA bits4-5, gOBJ bits6-7)
    byte 1         reserved
    byte 2 FAULT   (gFLT low nibble, kFLT high nibble)
    byte 3 gPR     echo of the requested position
    byte 4 gPO     actual position, 0 = open .. 255 = closed
    byte 5 gCU     motor current, 10 mA per count
"""

SERIAL = dict(baudrate=115200, bytesize=8, parity="N", stopbits=1)
DEFAULT_SLAVE_ID = 9

COMMAND_REGISTER = 0x03E8
STATUS_REGISTER = 0x07D0
COMMAND_REGISTERS = 3
STATUS_REGISTERS = 3

FC_READ_HOLDING = 0x03
FC_READ_INPUT = 0x04
FC_WRITE_MULTIPLE = 0x10

# action byte bits
rACT = 0x01
rGTO = 0x08
rATR = 0x10
rARD = 0x20

# status byte fields: (shift, mask)
gACT = (0, 0x1)
gGTO = (3, 0x1)
gSTA = (4, 0x3)
gOBJ = (6, 0x3)

GSTA_RESET = 0
GSTA_ACTIVATING = 1
GSTA_ACTIVATED = 3

POSITION_MAX = 255
CURRENT_A_PER_COUNT = 0.010

# 2F-140 speed and force ranges (m/s, N): byte 0 maps to the minimum, 255 to the
# maximum; the maximum comes from the config (gripper.max_speed_m_s, max_force_n).
MIN_SPEED_M_S = 0.030
MIN_FORCE_N = 10.0

# gFLT codes: (severity, text). Major faults latch until a reset (rACT 0 -> 1).
FAULTS = {
    0x00: ("none", "no fault"),
    0x05: ("priority", "action delayed: the (re)activation must complete first"),
    0x07: ("priority", "the activation bit must be set before an action"),
    0x08: ("minor", "maximum operating temperature exceeded (>= 85 C); let it cool below 80 C"),
    0x09: ("minor", "no communication for at least 1 s"),
    0x0A: ("major", "under minimum operating voltage"),
    0x0B: ("major", "automatic release in progress"),
    0x0C: ("major", "internal fault; contact Robotiq support"),
    0x0D: ("major", "activation fault: check nothing blocks the fingers"),
    0x0E: ("major", "overcurrent triggered"),
    0x0F: ("major", "automatic release completed"),
}


def fault_info(code: int) -> tuple[str, str]:
    """(severity, text) of a gFLT code; unknown codes count as major."""
    return FAULTS.get(code, ("major", f"unknown fault 0x{code:02X}"))
