"""The Device contract: connection state is enforced once, in the base class."""

import pytest

from core.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError
from drivers.interfaces import Device, Health


class Counting(Device):
    def __init__(self):
        super().__init__("counting")
        self.opened = self.closed = 0

    def _connect(self):
        self.opened += 1

    def _close(self):
        self.closed += 1

    def read(self):
        self.require_connected()
        return 1


def test_context_manager_connects_and_closes():
    dev = Counting()
    with dev as d:
        assert d.connected and d.read() == 1 and d.health().ok
    assert not dev.connected and (dev.opened, dev.closed) == (1, 1)


def test_double_connect_is_refused_and_close_is_idempotent():
    dev = Counting()
    dev.connect()
    with pytest.raises(DeviceAlreadyConnectedError, match="counting"):
        dev.connect()
    dev.close()
    dev.close()
    assert dev.closed == 1


def test_use_before_connect_says_what_to_do():
    dev = Counting()
    with pytest.raises(DeviceNotConnectedError, match="call connect"):
        dev.read()
    assert dev.health() == Health(ok=False, state="disconnected", detail="counting is not connected")


def test_failed_connect_leaves_device_disconnected():
    class Broken(Counting):
        def _connect(self):
            raise OSError("port gone")

    dev = Broken()
    with pytest.raises(OSError):
        dev.connect()
    assert not dev.connected
