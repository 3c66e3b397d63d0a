"""``cell doctor``: list serial ports and USB devices, match them to the config, print fixes.

``cell doctor [--config FILE] [--json] [--skip-network] [--skip-devices]`` (default config: the
shipped cell.yaml). Ports come from sysfs and USB ids from pyusb's descriptor cache; then every
device is probed at the protocol level under a short deadline: the UR5's RTDE version request
and controller version, its dashboard's welcome, the xela_server welcome, the Panda bridge's
state over Zenoh (network), a Modbus status read of the gripper and a Contactile frame
(devices: these open the serial ports, so run doctor while the cell is idle). Exit status 0
when every check passes, 1 (a DeviceError naming the failed checks) otherwise.
"""

import json
from dataclasses import asdict, dataclass, field

from config.loader import load_config, shipped_path
from config.schema import CellConfig
from core.errors import DeviceError
from drivers.inventory import (
    Finding,
    SerialPort,
    UsbAdapter,
    camera_findings,
    device_findings,
    list_serial_ports,
    list_usb_devices,
    network_findings,
    panda_bridge_finding,
    serial_findings,
    usb_findings,
)


@dataclass
class DoctorReport:
    ports: list[SerialPort] = field(default_factory=list)
    usb: list[UsbAdapter] = field(default_factory=list)
    findings: list[Finding] = field(default_factory=list)

    @property
    def failed(self) -> list[Finding]:
        return [f for f in self.findings if not f.ok]

    def text(self) -> str:
        lines = ["serial ports:"] + ([f"  {p.line()}" for p in self.ports] or ["  (none)"])
        lines += ["usb devices:"] + ([f"  {d.line()}" for d in self.usb] or ["  (none, or pyusb cannot list them)"])
        lines += ["checks:"] + [f"  {f.line()}" for f in self.findings]
        return "\n".join(lines)


def run_doctor(config: CellConfig, *, comports=None, usb_find=None, connect=None, find_library=None,
               access=None, network: bool = True, devices: bool = True) -> DoctorReport:
    """Inventory and findings; every hardware access is injectable for tests."""
    ports = list_serial_ports(comports)
    try:
        usb = list_usb_devices(usb_find)
    except Exception:  # reported as a finding by usb_findings below
        usb = []
    findings = serial_findings(config, ports, **({"access": access} if access else {}))
    findings += usb_findings(config, usb_find)
    findings += camera_findings(config.camera, usb_find=usb_find, find_library=find_library)
    if network:
        findings += network_findings(config, connect)
        findings.append(panda_bridge_finding(config))
    if devices:
        findings += device_findings(config, comports=comports)
    return DoctorReport(ports, usb, findings)


def cmd_doctor(args) -> int:
    config = load_config(args.config or shipped_path("cell"))
    report = run_doctor(config, network=not args.skip_network, devices=not args.skip_devices)
    if args.json:
        print(json.dumps({"ports": [asdict(p) for p in report.ports], "usb": [asdict(d) for d in report.usb],
                          "findings": [asdict(f) for f in report.findings]}, indent=2))
    else:
        print(report.text())
    if report.failed:
        names = ", ".join(f.name for f in report.failed)
        raise DeviceError(f"{len(report.failed)} of {len(report.findings)} checks failed ({names}); apply the fixes above")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("doctor", help="inventory serial ports, USB devices and services, with fix hints")
    p.add_argument("--config", default=None, help="config file (default: the shipped cell.yaml)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--skip-network", action="store_true", help="no network probes (UR5, xela_server, Panda bridge)")
    p.add_argument("--skip-devices", action="store_true", help="no serial probes (gripper Modbus, Contactile)")
    p.set_defaults(func=cmd_doctor)
