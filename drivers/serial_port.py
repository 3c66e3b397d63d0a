"""Which device path to open for a serial adapter: by its USB serial number, the path only as a fallback.

The Robotiq RS-485 converter and the XELA slcan adapter are both FTDI 0403:6015, so
/dev/ttyUSB0 and /dev/ttyUSB1 can swap at boot. With ``serial_number`` configured the
port is looked up among the ports the OS lists (pyserial's ``list_ports``, sysfs, no
libusb), then among the ``/dev/serial/by-id`` links udev makes (their names end in
``_<serial>-if<NN>[-port<N>]``). The configured ``port`` is used as is only when no
serial number is configured (also for pyserial URLs and the fakes' ptys).
"""

import os
import re
from typing import Callable, Iterable

from core.errors import DeviceError

BY_ID_DIR = "/dev/serial/by-id"


def _listed(comports: Callable[[], Iterable] | None) -> list[tuple[str, str]]:
    """(device, serial number) of every port the OS lists."""
    if comports is None:
        from serial.tools.list_ports import comports
    return [(p.device, p.serial_number or "") for p in comports()]


def _by_id(serial_number: str, by_id_dir: str) -> list[str]:
    try:
        names = sorted(os.listdir(by_id_dir))
    except OSError:
        return []
    pattern = re.compile(r"_" + re.escape(serial_number) + r"-if\d+")
    return [os.path.join(by_id_dir, n) for n in names if pattern.search(n)]


def resolve_serial_port(what: str, section: str, port: str, serial_number: str, *,
                        comports: Callable[[], Iterable] | None = None, by_id_dir: str = BY_ID_DIR) -> str:
    """The device path to open for ``what`` (config fields ``section.port`` / ``section.serial_number``).

    DeviceError when the serial number is not plugged in; it names the configured path and
    the serial number found there, so a swapped or replaced adapter is recognised.
    """
    if not serial_number:
        return port
    listed = _listed(comports)
    hits = [dev for dev, sn in listed if sn == serial_number] or _by_id(serial_number, by_id_dir)
    if hits:
        return hits[0]
    at_port = next((sn for dev, sn in listed if port and os.path.realpath(dev) == os.path.realpath(port)), None)
    seen = ", ".join(f"{dev} serial {sn or '?'}" for dev, sn in listed) or "none"
    there = (f"{section}.port {port} is an adapter with serial {at_port or '?'}, not {serial_number}"
             if at_port is not None else f"{section}.port {port or '(unset)'} is not one of them")
    raise DeviceError(f"{what}: no serial port has serial number {serial_number} (ports: {seen}); {there}. "
                      f"Plug the adapter in, or set {section}.serial_number to the adapter's serial "
                      f"(cell doctor lists them)")
