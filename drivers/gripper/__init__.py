"""The Robotiq 2F-140 gripper over Modbus RTU (pymodbus), its register tables and CRC framing."""

from core.exports import lazy_exports

_EXPORTS = {
    "crc16": "modbus_rtu",
    "crc_ok": "modbus_rtu",
    "parse_read_response": "modbus_rtu",
    "read_request": "modbus_rtu",
    "read_response_length": "modbus_rtu",
    "with_crc": "modbus_rtu",
    "write_request": "modbus_rtu",
    "RobotiqGripper": "robotiq",
    "decode_status": "robotiq",
    "position_to_width": "robotiq",
    "scale_to_byte": "robotiq",
    "width_to_position": "robotiq",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
