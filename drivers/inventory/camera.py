"""What the cell checks before it opens a camera: USB ids (pyusb) and native libraries.

Nothing here opens a device or loads a camera library: pyusb only reads the USB
descriptors the kernel already has, and ``ctypes.util.find_library`` only searches
the linker cache. Both are injectable so tests run without devices.
"""

from pathlib import Path
from typing import Callable

from config.schema import CameraConfig
from core.errors import DeviceError
from drivers.camera import (
    AZURE_KINECT_PIDS,
    AZURE_KINECT_VID,
    K4A_FIX,
    LIBUSB_FIX,
    REALSENSE_PIDS,
    USB_FIX,
    UsbDevice,
    UsbFind,
    azure_kinect_usb,
    k4a_library,
    realsense_usb,
)
from drivers.inventory.types import Finding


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
    from drivers.camera import describe_replay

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
