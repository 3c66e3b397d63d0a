"""LineSlcanBus reads the same lines as python-can's own slcan bus, from the same bytes.

Both run over pyserial's ``loop://`` (what is written is read back), so python-can's byte-at-a-
time ``_read`` is the reference for the whole-line one: same lines, same messages, same
errors, whatever the chunking of the stream.
"""

import can
import pytest
from can.interfaces.slcan import slcanBus

from drivers.tactile.xela.slcan_lines import LineSlcanBus

STREAM = (b"t7108" + b"00" * 8 + b"\r"  # a standard frame
          + b"T000007118" + b"11" * 8 + b"\r"  # an extended one
          + b"\a"  # an error (BEL) line
          + b"r7123\r"  # a remote frame
          + b"z\r"  # an acknowledgement
          + b"t7132ABCD\r")


def _bus(kind):
    bus = kind(channel="loop://", sleep_after_open=0.0)
    bus.flush()  # the open/close commands it wrote came back
    return bus


def _lines(bus, chunks) -> list:
    port, lines = bus.serialPortOrig, []
    for chunk in chunks:
        port.write(chunk)
        while True:
            line = bus._read(0.0)
            if line is None:
                break
            lines.append(line)
    return lines


@pytest.mark.parametrize("chunk", [1, 3, 7, len(STREAM)])
def test_the_same_lines_as_python_cans_own_slcan_read(chunk):
    chunks = [STREAM[i:i + chunk] for i in range(0, len(STREAM), chunk)]
    reference, fast = _bus(slcanBus), _bus(LineSlcanBus)
    try:
        expected = _lines(reference, chunks)
        assert len(expected) == 6
        assert _lines(fast, chunks) == expected
    finally:
        reference.shutdown()
        fast.shutdown()


def test_the_same_messages_and_the_same_error_on_non_ascii():
    reference, fast = _bus(slcanBus), _bus(LineSlcanBus)
    try:
        for bus in (reference, fast):
            bus.serialPortOrig.write(STREAM)
        for _ in range(6):
            a, b = reference.recv(0.1), fast.recv(0.1)
            assert (a is None) == (b is None)
            if a is not None:
                assert a.equals(b, timestamp_delta=None)
        for bus in (reference, fast):
            bus.serialPortOrig.write(b"t71\xff2ABCD\r")
            with pytest.raises(can.CanOperationError) as err:
                bus.recv(0.1)
            assert isinstance(err.value.__cause__, UnicodeDecodeError)
    finally:
        reference.shutdown()
        fast.shutdown()
