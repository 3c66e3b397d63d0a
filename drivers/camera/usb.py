"""The cameras' USB functions as the kernel lists them (pyusb), and where libk4a is.

Nothing here opens a device or loads a camera library: pyusb only reads the USB
descriptors the kernel already has, and ``ctypes.util.find_library`` only searches
the linker cache. Both are injectable so tests run without devices. The drivers use
these checks before they open a camera; ``cell doctor`` reports them
(``drivers.inventory.camera``).
"""

import ctypes.util
from dataclasses import dataclass
from typing import Callable, Iterable

from core.errors import DeviceError

AZURE_KINECT_VID = 0x045E
AZURE_KINECT_PIDS = {0x097C: "depth", 0x097D: "colour"}
REALSENSE_VID = 0x8086
REALSENSE_PIDS = {0x0AD3: "D415", 0x0B07: "D435", 0x0B3A: "D435i", 0x0B5C: "D455", 0x0B5B: "D405", 0x0B64: "L515"}

LIBUSB_FIX = "install the Debian package libusb-1.0-0 (pyusb and open3d load libusb-1.0.so.0)"
USB_FIX = ("plug the camera into a USB 3 port with its own power supply connected, check `lsusb`, "
           "and replug it; a hub or a USB 2 port is not enough")

UsbFind = Callable[..., Iterable]


@dataclass(frozen=True)
class UsbDevice:
    """A USB device as the kernel lists it (no device is opened)."""

    vid: int
    pid: int
    bus: int | None = None
    address: int | None = None

    @property
    def usb_id(self) -> str:
        return f"{self.vid:04x}:{self.pid:04x}"


def _pyusb_find(**match) -> Iterable:
    import usb.core

    return usb.core.find(find_all=True, **match)


def list_usb(vid: int, usb_find: UsbFind | None = None) -> list[UsbDevice]:
    """Every USB device of one vendor; raises DeviceError when no libusb backend exists.

    ``usb_find()`` lists every device (``usb.core.find(find_all=True)`` by default, the
    call shape ``cell doctor``'s other checks use too); the vendor is filtered here.
    """
    find = usb_find or _pyusb_find
    try:
        found = list(find() or [])
    except Exception as exc:  # usb.core.NoBackendError and friends: pyusb cannot see the bus
        raise DeviceError(f"cannot list USB devices ({type(exc).__name__}: {exc}); {LIBUSB_FIX}") from exc
    return [UsbDevice(int(d.idVendor), int(d.idProduct), getattr(d, "bus", None), getattr(d, "address", None))
            for d in found if int(d.idVendor) == vid]


def azure_kinect_usb(usb_find: UsbFind | None = None) -> list[UsbDevice]:
    """The Azure Kinect's depth (045e:097c) and colour (045e:097d) USB functions present."""
    return [d for d in list_usb(AZURE_KINECT_VID, usb_find) if d.pid in AZURE_KINECT_PIDS]


def realsense_usb(usb_find: UsbFind | None = None) -> list[UsbDevice]:
    """Intel (8086:*) USB devices; RealSense models are named in REALSENSE_PIDS."""
    return list_usb(REALSENSE_VID, usb_find)


def k4a_library(find_library: Callable[[str], str | None] | None = None) -> str | None:
    """Where the linker finds libk4a (None: not installed)."""
    return (find_library or ctypes.util.find_library)("k4a")
