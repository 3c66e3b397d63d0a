"""Protocol-level probes of the serial devices, each under a short deadline: a Modbus status
read of the Robotiq gripper (through its own driver) and a Contactile PTSCOM 2.0 frame.

The PTSCOM 2.0 sources name no info or version request (docs/tactile.md), so the
Contactile probe listens for one checked frame and reports its sensors and pillars.
Ports are found by serial number like the drivers do (``drivers/serial_port.py``).
"""

import time

import serial

from config.schema import CellConfig, TactileSensorConfig
from core.errors import CellError, DeviceTimeout
from drivers.inventory.types import Finding
from drivers.serial_port import resolve_serial_port

PROBE_TIMEOUT_S = 0.5


def gripper_finding(config: CellConfig, timeout_s: float = PROBE_TIMEOUT_S, comports=None) -> Finding:
    from drivers.gripper import RobotiqGripper  # late: pymodbus only when probing

    cfg = config.gripper.model_copy(update={"modbus_timeout_s": timeout_s})
    gripper = RobotiqGripper(cfg, retries=0, comports=comports)
    try:
        gripper.connect()
        status = gripper.status()
    except CellError as exc:
        fix = ("check the RS-485 wiring, the gripper's 24 V supply and gripper.slave_id (default 9)"
               if isinstance(exc, DeviceTimeout) else "plug the adapter in and check gripper.serial_number (see the gripper port check)")
        return Finding("gripper modbus", False, f"status read failed: {exc}", fix)
    finally:
        gripper.close()
    state = "activated" if status.activated else "not activated (the cycle activates it)"
    fault = f", fault 0x{status.fault_code:02X} {status.fault_text}" if status.fault_code else ""
    return Finding("gripper modbus", not status.fault_code, f"slave {cfg.slave_id} {state}, opening "
                   f"{status.width_m * 1000:.0f} mm{fault}", "" if not status.fault_code else
                   "clear the fault: reset and activate the gripper (cell run does), check for a jam")


def contactile_finding(sensor: TactileSensorConfig, section: str, timeout_s: float = PROBE_TIMEOUT_S,
                       comports=None) -> Finding:
    from drivers.tactile.contactile.framing import FrameParser  # late: numpy only when probing

    name = f"tactile {sensor.name} stream"
    try:
        path = resolve_serial_port(f"tactile {sensor.name}", section, sensor.port, sensor.serial_number,
                                   comports=comports)
        port = serial.serial_for_url(path, baudrate=sensor.serial_baudrate, timeout=0.02)
    except (CellError, serial.SerialException, OSError, ValueError) as exc:
        return Finding(name, False, f"cannot open: {exc}", "plug the PTS controller in (check `dmesg`) and "
                       f"check {section}.serial_number / port")
    parser, received, deadline = FrameParser(), 0, time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            data = port.read(port.in_waiting or 1)
            received += len(data)
            frames = parser.feed(data)
            if frames:
                f = frames[0]
                layout = " + ".join(str(len(s.pillars)) for s in f.sensors)
                return Finding(name, True, f"{path}: PTSCOM 2.0 frame, packet {f.seq}, pillars {layout}")
    except (serial.SerialException, OSError) as exc:
        return Finding(name, False, f"{path}: read failed: {exc}", "replug the controller")
    finally:
        port.close()
    if received:
        return Finding(name, False, f"{path}: {received} bytes in {timeout_s} s but no valid PTSCOM 2.0 frame "
                       f"({parser.counters.corrupt} corrupt)", "check it is a PapillArray PTS controller on firmware "
                       "speaking PTSCOM 2.0 (docs/tactile.md)")
    return Finding(name, False, f"{path}: opens but sends nothing in {timeout_s} s",
                   "power-cycle the PTS controller; check the sensors are plugged into it")


def device_findings(config: CellConfig, timeout_s: float = PROBE_TIMEOUT_S, comports=None) -> list[Finding]:
    findings = []
    if config.gripper.port != "sim":
        findings.append(gripper_finding(config, timeout_s, comports))
    for i, t in enumerate(config.tactile):
        if t.kind == "contactile" and t.transport == "serial":
            findings.append(contactile_finding(t, f"tactile.{i}", timeout_s, comports))
    return findings
