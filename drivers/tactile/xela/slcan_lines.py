"""python-can's slcan bus, reading whole lines instead of one byte per call.

python-can's ``slcanBus._read`` pulls the serial port one ``read(1)`` at a time and
appends each byte to its buffer until a line ends (CR, or BEL for an error). For one
XELA array at 100 Hz (46 CAN frames per sample, ~1,300 bytes) that is ~130,000 Python
calls a second with the interpreter lock held, and it was what kept the other tactile
reader of the process waiting: ``cell bench tactile`` measured the Contactile p99 at
~1x the bare pty reader when it was read alone and at 4-7x beside XELA. This subclass
drains what the port has in one ``read`` and cuts lines out of its buffer; python-can
still parses every line into its ``Message`` (``_recv_internal`` is untouched), so the
wire format stays the library's. ``_read`` is a private method: python-can is pinned
(4.6.1) and tests/drivers/test_xela_slcan_lines.py checks that both give the same
lines for the same bytes.
"""

import serial
from can.exceptions import error_check
from can.interfaces.slcan import slcanBus


class LineSlcanBus(slcanBus):
    """``can.Bus(interface="slcan", ...)`` with line-at-a-time reads (same arguments)."""

    def _read(self, timeout: float | None) -> str | None:
        deadline = serial.Timeout(timeout)
        port, buf = self.serialPortOrig, self._buffer
        with error_check("Could not read from serial device"):  # python-can's wrapping: CanOperationError
            expired = False
            while True:
                line = self._pop_line(buf)
                if line is not None or expired:
                    return line
                buf.extend(port.read(port.in_waiting or 1))  # blocks up to the port's own timeout
                expired = deadline.expired()

    @staticmethod
    def _pop_line(buf: bytearray) -> str | None:
        end = buf.find(b"\r")
        error = buf.find(b"\a", 0, end if end >= 0 else len(buf))  # an error line ended first
        end = error if error >= 0 else end
        if end < 0:
            return None
        line = buf[:end + 1].decode()  # non-ASCII raises UnicodeDecodeError, as in python-can's own _read
        del buf[:end + 1]
        return line
