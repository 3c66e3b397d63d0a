"""pyserial URL handler ``buffered://<device>``: a POSIX serial port read in chunks.

python-can's slcan backend reads one byte per ``read(1)`` call; on a plain
port each of those is a ``select`` plus a ``read`` system call, which cost
about 85 % of a core for one XELA array at 100 Hz (46 CAN frames per sample,
~100 kB/s). This subclass drains everything waiting in one system call and
serves ``read(1)`` from memory (measured: ~23 % of a core). It is registered
with pyserial's documented extension point, ``serial.protocol_handler_packages``,
by ``drivers.tactile.xela.can``; writes are untouched.
"""

import serial

SCHEME = "buffered://"


class Serial(serial.Serial):
    """A native serial port with a userspace receive buffer."""

    def __init__(self, *args, **kwargs):
        self._rx = b""
        self._pos = 0
        super().__init__(*args, **kwargs)

    @serial.Serial.port.setter
    def port(self, value):
        if isinstance(value, str) and value.lower().startswith(SCHEME):
            value = value[len(SCHEME):]
        serial.Serial.port.__set__(self, value)

    def _os_waiting(self) -> int:
        return serial.Serial.in_waiting.__get__(self)

    @property
    def in_waiting(self) -> int:
        return len(self._rx) - self._pos + self._os_waiting()

    def read(self, size: int = 1) -> bytes:
        end = self._pos + size
        if end <= len(self._rx):  # the fast path: served from memory
            start, self._pos = self._pos, end
            return self._rx[start:end]
        rest = self._rx[self._pos:]  # shorter than size: top up, blocking up to the timeout
        rest += super().read(max(self._os_waiting(), size - len(rest)))
        self._rx, self._pos = rest, min(size, len(rest))
        return rest[:self._pos]

    def reset_input_buffer(self) -> None:
        self._rx, self._pos = b"", 0
        super().reset_input_buffer()
