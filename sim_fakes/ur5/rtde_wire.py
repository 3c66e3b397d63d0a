"""The RTDE wire format, server side: package framing, variable types and recipes.

Every package is ``uint16 size`` (whole package, header included) + ``uint8 type``
+ payload, big-endian. A recipe is an ordered list of variable names; its data
package ('U') is ``uint8 recipe id`` + the fields packed in recipe order with the
struct codes of ``TYPE_CODES``. Only what a loopback fake controller needs.
"""

import re
import struct
from dataclasses import dataclass
from enum import IntEnum

HEADER = struct.Struct(">HB")


class Package(IntEnum):
    """RTDE package types (ASCII letters on the wire)."""

    REQUEST_PROTOCOL_VERSION = 86  # 'V'
    GET_URCONTROL_VERSION = 118  # 'v'
    TEXT_MESSAGE = 77  # 'M'
    DATA_PACKAGE = 85  # 'U'
    SETUP_OUTPUTS = 79  # 'O'
    SETUP_INPUTS = 73  # 'I'
    START = 83  # 'S'
    PAUSE = 80  # 'P'


TYPE_CODES = {"BOOL": "?", "UINT8": "B", "UINT32": "I", "UINT64": "Q", "INT32": "i", "DOUBLE": "d",
              "VECTOR3D": "3d", "VECTOR6D": "6d", "VECTOR6INT32": "6i", "VECTOR6UINT32": "6I"}
VECTOR_LENGTH = {"VECTOR3D": 3, "VECTOR6D": 6, "VECTOR6INT32": 6, "VECTOR6UINT32": 6}

# Controller outputs (UR's RTDE guide, PolyScope 5.11). ur_rtde parses with its own
# table, so these types must match it (e.g. runtime_state UINT32, digital bits UINT64).
_V6 = "VECTOR6D"
OUTPUT_TYPES = {
    "timestamp": "DOUBLE", "target_q": _V6, "target_qd": _V6, "target_qdd": _V6, "target_current": _V6,
    "target_moment": _V6, "actual_q": _V6, "actual_qd": _V6, "actual_qdd": _V6, "actual_current": _V6,
    "actual_current_window": _V6, "joint_control_output": _V6, "actual_TCP_pose": _V6,
    "actual_TCP_speed": _V6, "actual_TCP_force": _V6, "target_TCP_pose": _V6, "target_TCP_speed": _V6,
    "actual_digital_input_bits": "UINT64", "joint_temperatures": _V6, "actual_execution_time": "DOUBLE",
    "robot_mode": "INT32", "joint_mode": "VECTOR6INT32", "safety_mode": "INT32", "safety_status": "INT32",
    "actual_tool_accelerometer": "VECTOR3D", "speed_scaling": "DOUBLE", "target_speed_fraction": "DOUBLE",
    "actual_momentum": "DOUBLE", "actual_main_voltage": "DOUBLE", "actual_robot_voltage": "DOUBLE",
    "actual_robot_current": "DOUBLE", "actual_joint_voltage": _V6, "actual_digital_output_bits": "UINT64",
    "runtime_state": "UINT32", "elbow_position": "VECTOR3D", "elbow_velocity": "VECTOR3D",
    "robot_status_bits": "UINT32", "safety_status_bits": "UINT32", "analog_io_types": "UINT32",
    "standard_analog_input0": "DOUBLE", "standard_analog_input1": "DOUBLE",
    "standard_analog_output0": "DOUBLE", "standard_analog_output1": "DOUBLE", "io_current": "DOUBLE",
    "tool_mode": "UINT32", "tool_analog_input_types": "UINT32", "tool_analog_input0": "DOUBLE",
    "tool_analog_input1": "DOUBLE", "tool_output_voltage": "INT32", "tool_output_current": "DOUBLE",
    "tool_temperature": "DOUBLE", "tcp_force_scalar": "DOUBLE", "ft_raw_wrench": _V6, "payload": "DOUBLE",
    "payload_cog": "VECTOR3D", "payload_inertia": _V6, "script_control_line": "UINT32",
    "actual_current_as_torque": _V6, "output_bit_registers0_to_31": "UINT32",
    "output_bit_registers32_to_63": "UINT32", "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
}
INPUT_TYPES = {
    "speed_slider_mask": "UINT32", "speed_slider_fraction": "DOUBLE", "standard_digital_output_mask": "UINT8",
    "standard_digital_output": "UINT8", "configurable_digital_output_mask": "UINT8",
    "configurable_digital_output": "UINT8", "tool_digital_output_mask": "UINT8", "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8", "standard_analog_output_type": "UINT8",
    "standard_analog_output_0": "DOUBLE", "standard_analog_output_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32", "input_bit_registers32_to_63": "UINT32",
    "external_force_torque": _V6,
}
# General purpose registers: 48 int and 48 double registers each way, bit registers 64..127.
_REGISTER = re.compile(r"^(input|output)_(int|double|bit)_register_(\d+)$")
_REGISTER_TYPES = {"int": ("INT32", 48), "double": ("DOUBLE", 48), "bit": ("BOOL", 128)}


def register_of(name: str) -> tuple[str, str, int] | None:
    """``(direction, kind, index)`` of a general purpose register name, else None."""
    m = _REGISTER.match(name)
    if not m:
        return None
    kind, index = m.group(2), int(m.group(3))
    if index >= _REGISTER_TYPES[kind][1] or (kind == "bit" and index < 64):
        return None
    return m.group(1), kind, index


def variable_type(name: str, *, inputs: bool) -> str | None:
    """RTDE type of a variable the client asks for, or None (NOT_FOUND)."""
    reg = register_of(name)
    if reg is not None:
        direction, kind, _ = reg
        # Outputs may read input registers too; inputs may only write input registers.
        if inputs and direction != "input":
            return None
        return _REGISTER_TYPES[kind][0]
    return (INPUT_TYPES if inputs else OUTPUT_TYPES).get(name)


def frame(ptype: int, payload: bytes = b"") -> bytes:
    """One package: header + payload."""
    return HEADER.pack(HEADER.size + len(payload), ptype) + payload


class Deframer:
    """Splits a TCP byte stream into ``(type, payload)`` packages."""

    def __init__(self):
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        self._buf += data
        out = []
        while len(self._buf) >= HEADER.size:
            size, ptype = HEADER.unpack_from(self._buf)
            if size < HEADER.size:
                raise ValueError(f"RTDE package size {size} is smaller than its header")
            if len(self._buf) < size:
                break
            out.append((ptype, bytes(self._buf[HEADER.size:size])))
            del self._buf[:size]
        return out


@dataclass
class Recipe:
    """One set-up recipe: names and types in order, and its packer."""

    recipe_id: int
    names: list[str]
    types: list[str]

    def __post_init__(self):
        self.struct = struct.Struct(">" + "".join(TYPE_CODES[t] for t in self.types))
        self._lengths = [VECTOR_LENGTH.get(t, 0) for t in self.types]

    def pack(self, values: list) -> bytes:
        """A data package payload (recipe id first) from one value per variable."""
        flat = []
        for value, n in zip(values, self._lengths):
            if n:
                flat.extend(value)
            else:
                flat.append(value)
        return bytes([self.recipe_id]) + self.struct.pack(*flat)

    def unpack(self, payload: bytes) -> dict:
        """Variables of a data package payload (recipe id byte already stripped)."""
        flat = self.struct.unpack(payload)
        out, i = {}, 0
        for name, n in zip(self.names, self._lengths):
            if n:
                out[name] = flat[i:i + n]
                i += n
            else:
                out[name] = flat[i]
                i += 1
        return out


def parse_names(payload: bytes) -> list[str]:
    """Comma-separated variable names (ur_rtde adds a trailing comma)."""
    return [n for n in payload.decode("ascii", "replace").split(",") if n]


def setup_reply(recipe_id: int, types: list[str | None], *, inputs: bool) -> bytes:
    """'O'/'I' answer: recipe id + types; unknown names answer NOT_FOUND."""
    text = ",".join(t or "NOT_FOUND" for t in types)
    return frame(Package.SETUP_INPUTS if inputs else Package.SETUP_OUTPUTS, bytes([recipe_id]) + text.encode())


def text_message(message: str, source: str = "fake_ur_controller", level: int = 1) -> bytes:
    """'M' package, protocol v2 layout: length-prefixed message and source, then a level."""
    m, s = message.encode()[:255], source.encode()[:255]
    return frame(Package.TEXT_MESSAGE, bytes([len(m)]) + m + bytes([len(s)]) + s + bytes([level]))
