"""USB adapters of the gripper and tactile sensors as pyusb sees them (no device is claimed).

Reading a serial number sends a string-descriptor request, which needs write
access to the device node: when that fails the adapter is still listed, with
``serial_number`` None and ``readable`` False, and the finding says how to fix
the permissions. ``usb_find`` is injectable (same call shape as
``usb.core.find(find_all=True, **match)``), so tests pass pyusb a fake backend.
"""

from dataclasses import dataclass
from typing import Callable, Iterable

from config.schema import CellConfig
from drivers.inventory.types import Finding

FTDI_ID = (0x0403, 0x6015)
PCAN_ID = (0x0C72, 0x000C)
KNOWN = {FTDI_ID: "FTDI USB-serial (Robotiq RS-485 / XELA slcan)", PCAN_ID: "PEAK PCAN-USB",
         (0x045E, 0x097C): "Azure Kinect depth", (0x045E, 0x097D): "Azure Kinect colour"}
LIBUSB_FIX = "install the Debian package libusb-1.0-0 (pyusb loads libusb-1.0.so.0)"
UDEV_FIX = ('add a udev rule, e.g. /etc/udev/rules.d/99-cell.rules: SUBSYSTEM=="usb", ATTR{idVendor}=="0403", '
            'ATTR{idProduct}=="6015", MODE="0664", GROUP="dialout"; then `udevadm control --reload` and replug')

UsbFind = Callable[..., Iterable]


@dataclass(frozen=True)
class UsbAdapter:
    vid: int
    pid: int
    serial_number: str | None
    bus: int | None
    address: int | None
    readable: bool

    def line(self) -> str:
        label = KNOWN.get((self.vid, self.pid), "")
        serial = self.serial_number if self.readable else "(unreadable)"
        return f"{self.vid:04x}:{self.pid:04x}  bus {self.bus} address {self.address}  serial {serial or '-'}  {label}"


def _pyusb_find(**match) -> Iterable:
    import usb.core

    return usb.core.find(find_all=True, **match)


def _serial_of(device) -> tuple[str | None, bool]:
    try:
        return device.serial_number, True
    except Exception:  # ValueError (no langid), usb.core.USBError (permissions), NotImplementedError
        return None, False


def list_usb_devices(usb_find: UsbFind | None = None) -> list[UsbAdapter]:
    """Every USB device; raises whatever pyusb raises (NoBackendError when libusb is missing)."""
    found = []
    for d in (usb_find or _pyusb_find)():
        serial, readable = _serial_of(d) if (int(d.idVendor), int(d.idProduct)) in (FTDI_ID, PCAN_ID) else (None, True)
        found.append(UsbAdapter(int(d.idVendor), int(d.idProduct), serial, getattr(d, "bus", None),
                                getattr(d, "address", None), readable))
    return found


def _wanted(config: CellConfig) -> list[tuple[str, str, str, tuple[int, int]]]:
    """(name, config section, serial number, usb id) of each configured USB adapter."""
    wanted = []
    if config.gripper.port != "sim":
        wanted.append(("gripper", "gripper", config.gripper.serial_number, FTDI_ID))
    for i, t in enumerate(config.tactile):
        if t.transport == "can" and t.can_interface in ("slcan", "pcan"):
            usb_id = FTDI_ID if t.can_interface == "slcan" else PCAN_ID
            wanted.append((f"tactile {t.name}", f"tactile.{i}", t.serial_number, usb_id))
    return wanted


def usb_findings(config: CellConfig, usb_find: UsbFind | None = None) -> list[Finding]:
    """One finding per configured USB adapter (or one saying pyusb cannot see the bus)."""
    try:
        devices = list_usb_devices(usb_find)
    except Exception as exc:  # usb.core.NoBackendError and friends
        return [Finding("usb (pyusb)", False, f"cannot list USB devices ({type(exc).__name__}: {exc})", LIBUSB_FIX)]
    findings = []
    for name, section, serial, usb_id in _wanted(config):
        same_id = [d for d in devices if (d.vid, d.pid) == usb_id]
        ids = f"{usb_id[0]:04x}:{usb_id[1]:04x}"
        hits = [d for d in same_id if serial and d.serial_number == serial]
        if hits:
            d = hits[0]
            findings.append(Finding(f"{name} usb", True, f"{ids} serial {serial} on bus {d.bus} address {d.address}"))
        elif not same_id:
            findings.append(Finding(f"{name} usb", False, f"no {ids} ({KNOWN[usb_id]}) on USB",
                                    "plug the adapter in; check `lsusb` and `dmesg`"))
        elif any(not d.readable for d in same_id):
            findings.append(Finding(f"{name} usb", False, f"{len(same_id)} x {ids} present but their serial numbers "
                                    f"cannot be read (permissions)", UDEV_FIX))
        else:
            serials = ", ".join(str(d.serial_number) for d in same_id)
            what = f"none has serial {serial}" if serial else "no serial_number is configured"
            findings.append(Finding(f"{name} usb", False, f"{ids} present with serials {serials}; {what}",
                                    f"set {section}.serial_number to the serial printed on this adapter"))
    return findings
