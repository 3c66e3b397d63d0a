"""Serial ports the OS lists, matched to the configured gripper and tactile adapters.

``serial.tools.list_ports`` reads vid, pid and serial number from sysfs, without
libusb and without opening a port. The Robotiq RS-485 converter and the XELA
slcan adapter are both FTDI 0403:6015, so they can only be told apart by serial
number: a configured ``serial_number`` is matched first, the ``port`` path only
when none is configured.
"""

import os
from dataclasses import dataclass
from typing import Callable, Iterable

from config.schema import CellConfig
from drivers.inventory.types import Finding

FTDI_ID = (0x0403, 0x6015)
DIALOUT_FIX = "add yourself to the dialout group (sudo usermod -aG dialout $USER) and log in again"


@dataclass(frozen=True)
class SerialPort:
    """One port as listed: device path, USB vid/pid (None for non-USB ports), serial number."""

    device: str
    vid: int | None
    pid: int | None
    serial_number: str | None
    description: str = ""

    def line(self) -> str:
        ids = f"{self.vid:04x}:{self.pid:04x}" if self.vid is not None and self.pid is not None else "no usb id"
        return f"{self.device}  {ids}  serial {self.serial_number or '-'}  {self.description}"


@dataclass(frozen=True)
class SerialNeed:
    """A configured device that needs a serial port."""

    name: str  # e.g. "gripper", "tactile xela"
    section: str  # config path of its fields, e.g. "gripper", "tactile.0"
    port: str
    serial_number: str
    ftdi: bool  # behind an FTDI 0403:6015 adapter


def list_serial_ports(comports: Callable[[], Iterable] | None = None) -> list[SerialPort]:
    """Every serial port the OS lists; ``comports`` is injectable for tests."""
    if comports is None:
        from serial.tools.list_ports import comports
    return [SerialPort(p.device, p.vid, p.pid, p.serial_number, p.description or "") for p in comports()]


def serial_needs(config: CellConfig) -> list[SerialNeed]:
    """The configured devices that reach the host through a serial port."""
    needs = []
    if config.gripper.port != "sim":
        needs.append(SerialNeed("gripper", "gripper", config.gripper.port, config.gripper.serial_number, True))
    for i, t in enumerate(config.tactile):
        if t.transport == "serial" or (t.transport == "can" and t.can_interface == "slcan"):
            needs.append(SerialNeed(f"tactile {t.name}", f"tactile.{i}", t.port, t.serial_number,
                                    t.transport == "can"))
    return needs


def _resolves_to(path: str, device: str) -> bool:
    return bool(path) and os.path.realpath(path) == os.path.realpath(device)


def _match(need: SerialNeed, ports: list[SerialPort]) -> tuple[SerialPort | None, Finding | None]:
    if need.serial_number:
        hits = [p for p in ports if p.serial_number == need.serial_number]
        if hits:
            return hits[0], None
        ftdi = [p for p in ports if (p.vid, p.pid) == FTDI_ID]
        seen = ", ".join(f"{p.device} serial {p.serial_number or '?'}" for p in ftdi) or "none"
        return None, Finding(f"{need.name} port", False,
                             f"no serial port with serial number {need.serial_number} (FTDI 0403:6015 present: {seen})",
                             f"plug the adapter in, or set {need.section}.serial_number to the adapter's serial")
    hits = [p for p in ports if _resolves_to(need.port, p.device)]
    if hits:
        return hits[0], None
    return None, Finding(f"{need.name} port", False, f"{need.port or '(no port set)'} is not among the serial ports",
                         f"plug the adapter in (check `dmesg`), or set {need.section}.port")


def serial_findings(config: CellConfig, ports: list[SerialPort], *,
                    access: Callable[[str, int], bool] = os.access) -> list[Finding]:
    """One finding per configured serial device, plus the FTDI ambiguity check."""
    findings = []
    needs = serial_needs(config)
    for need in needs:
        port, problem = _match(need, ports)
        if problem is not None:
            findings.append(problem)
            continue
        ids = f"{port.vid:04x}:{port.pid:04x}" if port.vid is not None else "no usb id"
        if need.serial_number and need.port and not _resolves_to(need.port, port.device):
            findings.append(Finding(f"{need.name} port", False,
                                    f"serial {need.serial_number} is at {port.device}, but {need.section}.port is "
                                    f"{need.port}", f"set {need.section}.port to {port.device} (or its "
                                    f"/dev/serial/by-id link, which survives replugging)"))
        elif not access(port.device, os.R_OK | os.W_OK):
            findings.append(Finding(f"{need.name} port", False, f"{port.device} ({ids}) is not readable and writable",
                                    DIALOUT_FIX))
        else:
            findings.append(Finding(f"{need.name} port", True, f"{port.device} ({ids}, serial {port.serial_number or '-'})"))
    shared = [n for n in needs if n.ftdi]
    if len(shared) > 1 and not all(n.serial_number for n in shared):
        names = ", ".join(n.section for n in shared if not n.serial_number)
        findings.append(Finding("ftdi adapters", False, f"{len(shared)} devices share FTDI 0403:6015 but {names} "
                                f"has no serial_number", "set serial_number for each so the Robotiq and XELA "
                                "adapters cannot be swapped when replugged"))
    return findings
