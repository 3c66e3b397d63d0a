"""XELA uSkin wire formats as data: the raw CAN frame layout and the server's JSON keys.

Raw CAN (older 16-taxel boards, REFERENCE.md): the host starts a board with a
standard frame on id ``0x200 | board`` carrying ``[7, 0]``; taxel ``i`` then
answers on id ``0x710 + i`` with x, y, z as big-endian uint16 in bytes 1..6.
Byte 1 >= 250 marks a frame the board itself declares invalid. Arrays of more
than 16 taxels (the seed finger has 46) are assumed to continue the id range
(0x710 + 16, ...), one frame per taxel (unverified on hardware). Byte 0 and
byte 7 are not interpreted.
"""

# --- raw CAN ------------------------------------------------------------------------

START_ID_BASE = 0x200  # start frame id = START_ID_BASE | board id
START_PAYLOAD = bytes([7, 0])
TAXEL_ID_BASE = 0x710
MAX_TAXELS = 0xE0  # ids 0x710..0x7EF: the rest of the 11-bit space

# (axis, first byte, byte count); big-endian unsigned
TAXEL_FIELDS = (("x", 1, 2), ("y", 3, 2), ("z", 5, 2))
TAXEL_MIN_DLC = 7
INVALID_MARKER_BYTE = 1
INVALID_MARKER_MIN = 250

REST_COUNTS = 0x8000  # where raw values sit when unloaded (offset varies per taxel)
COUNTS_MAX = 0xFFFF

# slcan adapter (FTDI 0403:6015): serial line rate and the CAN bit rates it accepts
SLCAN_TTY_BAUD = 3_000_000
SLCAN_BITRATES = (10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 750_000, 1_000_000)

# --- xela_server WebSocket JSON -------------------------------------------------------
# One message per sample: {"message": <int>, "time": <s>, "sensors": <n>,
#   "<key>": {"sensor": "<key>", "model": "...", "taxels": N,
#             "data": "hhhh,hhhh,..." (3*N hex values x,y,z per taxel),
#             "calibrated": [3*N floats, N] (calibrated models only)}}
# The first message after connecting is {"message": "Welcome", ...}.

SERVER_PORT = 5000
KEY_MESSAGE = "message"
KEY_TIME = "time"
KEY_TAXELS = "taxels"
KEY_DATA = "data"
KEY_CALIBRATED = "calibrated"
WELCOME = "Welcome"
