"""Robotiq 2F-140 over Modbus RTU through pymodbus's serial client.

Why pymodbus and not raw pyserial: measured against the fake slave on a pty
(``cell bench tactile`` reports both), a status poll costs ~2-3 ms with
pymodbus (its sync client polls the port every 1 ms until the reply stops
growing) against ~0.2 ms raw. On the real RS-485 link the 115200-baud wire
time of a status round trip is already ~2 ms and the jaws take 0.1-1 s per
move, so the difference does not matter to any caller, while pymodbus gives a
maintained, tested RTU framer, CRC, retries and exception decoding for free.

Positions are linear in the stroke: rPR/gPO 0 = fully open (``stroke_m``),
255 = closed; speed and force bytes are linear between the 2F-140 minimum and
the configured maximum. Register layout and fault codes: ``drivers.gripper.tables``.
"""

import time

from pymodbus import FramerType
from pymodbus.client import ModbusSerialClient
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException

from config.schema import GripperConfig
from core.errors import DeviceError, DeviceTimeout, SafetyStop
from drivers.gripper import tables as R
from drivers.serial_port import resolve_serial_port
from drivers.interfaces import Gripper, GripperStatus, Health, ObjectDetection
from drivers.gripper.modbus_rtu import bytes_to_registers, registers_to_bytes


def _field(byte: int, spec: tuple[int, int]) -> int:
    shift, mask = spec
    return (byte >> shift) & mask


def width_to_position(width_m: float, stroke_m: float) -> int:
    """rPR byte of a jaw opening (m): 0 open .. 255 closed."""
    return int(round(R.POSITION_MAX * (1.0 - min(max(width_m / stroke_m, 0.0), 1.0))))


def position_to_width(position: int, stroke_m: float) -> float:
    """Jaw opening (m) of a gPO byte."""
    return stroke_m * (1.0 - position / R.POSITION_MAX)


def scale_to_byte(value: float, lo: float, hi: float) -> int:
    """A speed or force onto 0..255 between the device minimum ``lo`` and maximum ``hi``."""
    return int(round(255 * min(max((value - lo) / (hi - lo), 0.0), 1.0)))


def decode_status(data: bytes, stroke_m: float, t_ns: int) -> GripperStatus:
    """GripperStatus of the six status bytes (any six bytes decode; none raise)."""
    status, _, fault, _, position, current = bytes(data[:6]).ljust(6, b"\0")
    code = fault & 0x0F
    return GripperStatus(
        t_ns=t_ns,
        activated=_field(status, R.gSTA) == R.GSTA_ACTIVATED and bool(_field(status, R.gACT)),
        width_m=position_to_width(position, stroke_m),
        object_detection=ObjectDetection(_field(status, R.gOBJ)),
        fault_code=code,
        fault_text="" if code == 0 else R.fault_info(code)[1],
        current_a=current * R.CURRENT_A_PER_COUNT,
    )


class RobotiqGripper(Gripper):
    """The 2F-140 on an RS-485 adapter; ``config.port`` may be any pyserial URL."""

    def __init__(self, config: GripperConfig, name: str = "robotiq", *, retries: int = 1, comports=None):
        """``comports``: the port lister for opening by ``serial_number`` (default pyserial's)."""
        super().__init__(name)
        self.comports = comports
        self.config, self.stroke_m, self.retries = config, config.stroke_m, retries
        self._client: ModbusSerialClient | None = None
        self._last_position = 0

    # --- Device ---------------------------------------------------------------------

    def _connect(self) -> None:
        c = self.config
        path = resolve_serial_port(self.name, "gripper", c.port, c.serial_number, comports=self.comports)
        self._client = ModbusSerialClient(path, framer=FramerType.RTU, baudrate=c.baudrate, bytesize=8,
                                          parity="N", stopbits=1, timeout=c.modbus_timeout_s, retries=self.retries)
        if not self._client.connect():
            self._client = None
            raise DeviceError(f"{self.name}: cannot open {path}; check the RS-485 adapter is plugged in, "
                              f"gripper.serial_number matches it and you are in the dialout group (cell doctor)")

    def _close(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            client.close()

    def _health(self) -> Health:
        try:
            s = self.status()
        except DeviceError as exc:
            return Health(ok=False, state="no answer", detail=str(exc))
        severity = R.fault_info(s.fault_code)[0] if s.fault_code else "none"
        state = "fault" if severity == "major" else ("activated" if s.activated else "not activated")
        return Health(ok=severity != "major", state=state, detail=s.fault_text, counters={"fault_code": s.fault_code})

    # --- Modbus ---------------------------------------------------------------------

    def _call(self, what: str, fn, *args, **kwargs):
        self.require_connected()
        try:
            reply = fn(*args, device_id=self.config.slave_id, **kwargs)
        except ModbusIOException as exc:
            raise DeviceTimeout(f"{self.name}: no answer to {what} within {self.config.modbus_timeout_s} s "
                                f"(slave {self.config.slave_id}): check power, wiring and slave_id") from exc
        except (ConnectionException, OSError) as exc:
            raise DeviceError(f"{self.name}: link lost during {what}: {exc}; call reconnect()") from exc
        except ModbusException as exc:
            raise DeviceError(f"{self.name}: {what} failed: {exc}") from exc
        if reply.isError():
            raise DeviceError(f"{self.name}: {what} refused with Modbus exception {getattr(reply, 'exception_code', '?')}")
        return reply

    def _command(self, action: int, position: int = 0, speed: int = 0, force: int = 0) -> None:
        values = bytes_to_registers(bytes([action, 0, 0, position, speed, force]))
        self._call("command write", self._client.write_registers, R.COMMAND_REGISTER, values)

    def _status_bytes(self, count: int = R.STATUS_REGISTERS) -> bytes:
        reply = self._call("status read", self._client.read_holding_registers, R.STATUS_REGISTER, count=count)
        return registers_to_bytes(reply.registers)

    # --- Gripper --------------------------------------------------------------------

    def status(self) -> GripperStatus:
        return decode_status(self._status_bytes(), self.stroke_m, time.monotonic_ns())

    def reset(self) -> None:
        """rACT = 0: clears a latched major fault; the gripper must be activated again."""
        self._command(0)

    def activate(self, *, timeout_s: float | None = None) -> GripperStatus:
        """Reset, then activate (the jaws sweep open and closed) and wait for gSTA = 3."""
        timeout_s = self.config.activation_timeout_s if timeout_s is None else timeout_s
        self.reset()
        self._command(R.rACT)
        deadline = time.monotonic() + timeout_s
        while True:
            status_byte = self._status_bytes(1)[0]  # the one-register poll of the manual
            if _field(status_byte, R.gSTA) == R.GSTA_ACTIVATED:
                return self.status()
            if time.monotonic() >= deadline:
                s = self.status()
                raise DeviceTimeout(f"{self.name}: activation not finished after {timeout_s:.1f} s (gSTA="
                                    f"{_field(status_byte, R.gSTA)}, fault 0x{s.fault_code:02X} {s.fault_text or 'none'}); "
                                    f"check nothing blocks the fingers, then activate() again")
            time.sleep(self.config.poll_period_s)  # polling pace, not synchronisation

    def _check_ready(self) -> None:
        s = self.status()
        if s.fault_code and R.fault_info(s.fault_code)[0] == "major":
            raise DeviceError(f"{self.name}: major fault 0x{s.fault_code:02X} ({s.fault_text}); "
                              f"call activate() to reset and re-activate")
        if not s.activated:
            raise DeviceError(f"{self.name}: not activated; call activate() first")

    def move(self, width_m: float, speed_m_s: float, force_n: float, *, wait: bool = True,
             timeout_s: float = 5.0) -> GripperStatus:
        """Go to an opening (m) at a speed (m/s) with a grip force (N); wait for gOBJ != 0."""
        c = self.config
        for field, value, hi in (("width_m", width_m, self.stroke_m), ("speed_m_s", speed_m_s, c.max_speed_m_s),
                                 ("force_n", force_n, c.max_force_n)):
            if not 0.0 <= value <= hi:
                raise SafetyStop(f"{self.name}: {field}={value} outside [0, {hi}]; command within the gripper limits")
        self._check_ready()
        position = width_to_position(width_m, self.stroke_m)
        self._command(R.rACT | R.rGTO, position, scale_to_byte(speed_m_s, R.MIN_SPEED_M_S, c.max_speed_m_s),
                      scale_to_byte(force_n, R.MIN_FORCE_N, c.max_force_n))
        if not wait:
            return self.status()
        deadline = time.monotonic() + timeout_s
        while True:
            data = self._status_bytes()
            s = decode_status(data, self.stroke_m, time.monotonic_ns())
            if s.fault_code and R.fault_info(s.fault_code)[0] == "major":
                raise DeviceError(f"{self.name}: major fault 0x{s.fault_code:02X} during the move ({s.fault_text}); "
                                  f"call activate() to reset and re-activate")
            if data[3] == position and s.object_detection != ObjectDetection.MOVING:
                return s
            if time.monotonic() >= deadline:
                raise DeviceTimeout(f"{self.name}: move to {width_m * 1000:.1f} mm not finished in {timeout_s:.1f} s "
                                    f"(at {s.width_m * 1000:.1f} mm)")
            time.sleep(c.poll_period_s)  # polling pace, not synchronisation

    def stop(self) -> None:
        """rGTO = 0: the jaws stop where they are."""
        self._command(R.rACT)
