"""What the cell checks before it opens a camera: USB ids (pyusb) and native libraries.

Nothing here opens a device or loads a camera library: pyusb only reads the USB
descriptors the kernel already has, and ``ctypes.util.find_library`` only searches
the linker cache. Both are injectable so tests run without devices.
"""

import ctypes.util
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from config.schema import CameraConfig
from core.errors import DeviceError
from drivers.inventory_types import Finding

AZURE_KINECT_VID = 0x045E
AZURE_KINECT_PIDS = {0x097C: "depth", 0x097D: "colour"}
REALSENSE_VID = 0x8086
REALSENSE_PIDS = {0x0AD3: "D415", 0x0B07: "D435", 0x0B3A: "D435i", 0x0B5C: "D455", 0x0B5B: "D405", 0x0B64: "L515"}

K4A_FIX = ("install Microsoft's Azure Kinect Sensor SDK packages libk4a1.4 and libk4a1.4-dev "
           "(apt, from packages.microsoft.com; the first install asks you to accept the EULA): Open3D "
           "loads the unversioned libk4a.so that the -dev package provides; then add the udev rule "
           "99-k4a.rules from the Azure-Kinect-Sensor-SDK repository so the camera opens without root")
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


def _usb_finding(name: str, devices: list[UsbDevice], labels: dict[int, str], want: str) -> Finding:
    if not devices:
        return Finding(name, False, f"no {want} on USB", USB_FIX)
    listed = ", ".join(f"{d.usb_id} ({labels.get(d.pid, 'other')}) bus {d.bus} address {d.address}" for d in devices)
    return Finding(name, True, listed)


def _azure_findings(usb_find, find_library) -> list[Finding]:
    findings = []
    try:
        devices = azure_kinect_usb(usb_find)
        usb = _usb_finding("camera usb", devices, AZURE_KINECT_PIDS, "Azure Kinect (045e:097c depth, 045e:097d colour)")
        missing = set(AZURE_KINECT_PIDS) - {d.pid for d in devices}
        if devices and missing:
            gone = ", ".join(f"{AZURE_KINECT_VID:04x}:{p:04x} ({AZURE_KINECT_PIDS[p]})" for p in sorted(missing))
            usb = Finding("camera usb", False, f"{usb.detail}; missing {gone}", USB_FIX)
        findings.append(usb)
    except DeviceError as exc:
        findings.append(Finding("camera usb", False, str(exc), LIBUSB_FIX))
    lib = k4a_library(find_library)
    findings.append(Finding("libk4a", lib is not None, lib or "libk4a is not installed", "" if lib else K4A_FIX))
    return findings


def _realsense_findings(usb_find) -> list[Finding]:
    try:
        devices = realsense_usb(usb_find)
    except DeviceError as exc:
        return [Finding("camera usb", False, str(exc), LIBUSB_FIX)]
    return [_usb_finding("camera usb", devices, REALSENSE_PIDS, "Intel RealSense (8086:*)")]


def _replay_findings(path: str) -> list[Finding]:
    from drivers.camera_replay import describe_replay

    try:
        return [Finding("camera replay", True, describe_replay(Path(path)))]
    except DeviceError as exc:
        return [Finding("camera replay", False, str(exc), "record again with `cell camera record`, or fix replay_path")]


def camera_findings(config: CameraConfig, usb_find: UsbFind | None = None,
                    find_library: Callable[[str], str | None] | None = None) -> list[Finding]:
    """Everything ``cell doctor`` reports about the configured camera, without opening it."""
    if config.kind == "azure_kinect":
        return _azure_findings(usb_find, find_library)
    if config.kind == "realsense":
        return _realsense_findings(usb_find)
    if config.kind == "replay":
        return _replay_findings(config.replay_path)
    return [Finding("camera", True, "simulated camera (kind sim): no hardware to check")]
