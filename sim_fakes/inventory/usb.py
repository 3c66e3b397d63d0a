"""A fake libusb for pyusb: a ``usb.backend.IBackend`` serving descriptors of made-up devices.

pyusb runs its real code on top of it (``usb.core.find`` builds real ``Device``
objects; serial numbers come through real GET_DESCRIPTOR control transfers),
so inventory code is tested as it runs on the cell. A device with
``accessible=False`` refuses to open, as a device node without permission does.
"""

import errno
from dataclasses import dataclass
from types import SimpleNamespace

import usb.core
from usb.backend import IBackend

GET_DESCRIPTOR = 0x06
DESC_STRING = 0x03
LANGID_EN_US = 0x0409


@dataclass
class FakeUsbDevice:
    vid: int
    pid: int
    serial: str = ""
    product: str = ""
    manufacturer: str = ""
    bus: int = 1
    address: int = 2
    accessible: bool = True


class FakeUsbBackend(IBackend):
    """Enumerates ``devices``; string descriptors 1/2/3 = manufacturer/product/serial."""

    def __init__(self, devices: list[FakeUsbDevice]):
        self.devices = list(devices)

    def enumerate_devices(self):
        return iter(self.devices)

    def get_device_descriptor(self, dev: FakeUsbDevice):
        return SimpleNamespace(
            bLength=18, bDescriptorType=1, bcdUSB=0x0200, bDeviceClass=0, bDeviceSubClass=0, bDeviceProtocol=0,
            bMaxPacketSize0=64, idVendor=dev.vid, idProduct=dev.pid, bcdDevice=0x1000,
            iManufacturer=1 if dev.manufacturer else 0, iProduct=2 if dev.product else 0,
            iSerialNumber=3 if dev.serial else 0, bNumConfigurations=1, address=dev.address, bus=dev.bus,
            port_number=1, port_numbers=(1,), speed=3)

    def open_device(self, dev: FakeUsbDevice):
        if not dev.accessible:
            raise usb.core.USBError("Access denied (insufficient permissions)", errno.EACCES, errno.EACCES)
        return dev

    def close_device(self, dev_handle) -> None:
        pass

    def ctrl_transfer(self, dev_handle: FakeUsbDevice, bmRequestType, bRequest, wValue, wIndex, data, timeout):
        kind, index = wValue >> 8, wValue & 0xFF
        if bRequest != GET_DESCRIPTOR or kind != DESC_STRING:
            raise usb.core.USBError("Pipe error", errno.EPIPE, errno.EPIPE)
        if index == 0:
            payload = bytes([4, DESC_STRING]) + LANGID_EN_US.to_bytes(2, "little")
        else:
            text = {1: dev_handle.manufacturer, 2: dev_handle.product, 3: dev_handle.serial}.get(index, "")
            encoded = text.encode("utf-16-le")
            payload = bytes([2 + len(encoded), DESC_STRING]) + encoded
        n = min(len(payload), len(data))
        data[:n] = type(data)(data.typecode, payload[:n])
        return n


def fake_usb_find(devices: list[FakeUsbDevice]):
    """A ``usb_find(**match)`` that runs pyusb's real ``find`` on the fake backend."""
    backend = FakeUsbBackend(devices)
    return lambda **match: usb.core.find(find_all=True, backend=backend, **match)
