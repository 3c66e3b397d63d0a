"""Encode and decode the Panda bridge's payloads (layouts in ``drivers/panda/keys.py``).

State and servo setpoints are fixed-size little-endian binaries (384 and 64 bytes),
so that a 200 Hz stream costs microseconds to pack and parse; commands and replies
are JSON, as they are rare and worth reading in a log.
"""

import json
import math
import struct
from dataclasses import dataclass

import numpy as np

from drivers.interfaces import SafetyState
from drivers.panda.keys import (COMMAND_FIELDS, ERROR_NAMES, MOTION_PHASES, REQUIRED, ROBOT_MODES,
                                SERVO_LAYOUT, STATE_LAYOUT, STATE_MAGIC)

N_DOF = 7


def _struct(layout) -> struct.Struct:
    return struct.Struct("<" + "".join(code for _, code, _ in layout))


STATE_STRUCT = _struct(STATE_LAYOUT)
SERVO_STRUCT = _struct(SERVO_LAYOUT)


class BadRequest(ValueError):
    """A command payload that does not match COMMAND_FIELDS."""


@dataclass(frozen=True)
class PandaState:
    """One state sample of the Panda, as the bridge publishes it.

    ``t_ns``: bridge ``monotonic_ns`` at read time. ``q`` (rad), ``dq`` (rad/s),
    ``T_base_flange`` 4x4 in panda_link0 (m), ``wrench_ext`` (6,) external wrench at
    the stiffness frame K (the end effector by default) in the base frame (N, Nm),
    ``tau_ext`` (7,) (Nm). ``mode`` and ``motion`` are codes of ROBOT_MODES and
    MOTION_PHASES; ``errors`` a bit mask over ERROR_NAMES.
    """

    seq: int
    t_ns: int
    q: np.ndarray
    dq: np.ndarray
    T_base_flange: np.ndarray
    wrench_ext: np.ndarray
    tau_ext: np.ndarray
    gripper_width_m: float
    gripper_grasped: bool
    mode: int
    motion: int
    errors: int = 0

    @property
    def mode_name(self) -> str:
        return ROBOT_MODES.get(self.mode, ("unknown", None))[0]

    @property
    def motion_name(self) -> str:
        return MOTION_PHASES[self.motion] if self.motion < len(MOTION_PHASES) else "unknown"

    @property
    def safety_state(self) -> SafetyState:
        return ROBOT_MODES.get(self.mode, ("unknown", SafetyState.FAULT))[1]

    @property
    def error_names(self) -> tuple[str, ...]:
        return error_names(self.errors)

    @property
    def external_force_n(self) -> float:
        """Magnitude of the estimated external force (N)."""
        return float(np.linalg.norm(self.wrench_ext[:3]))


def error_mask(active_names) -> int:
    """Bit mask of the libfranka error names in ``active_names``."""
    mask = 0
    for name in active_names:
        mask |= 1 << ERROR_NAMES.index(name)
    return mask


def error_names(mask: int) -> tuple[str, ...]:
    return tuple(name for i, name in enumerate(ERROR_NAMES) if mask >> i & 1)


def encode_state(s: PandaState) -> bytes:
    return STATE_STRUCT.pack(
        STATE_MAGIC, s.seq, s.t_ns, *np.asarray(s.q, float), *np.asarray(s.dq, float),
        *np.asarray(s.T_base_flange, float).reshape(16), *np.asarray(s.wrench_ext, float),
        *np.asarray(s.tau_ext, float), float(s.gripper_width_m), s.mode, s.motion,
        1 if s.gripper_grasped else 0, s.errors)


def decode_state(payload: bytes) -> PandaState:
    """Parse a state payload; ValueError when its size or magic is wrong."""
    if len(payload) != STATE_STRUCT.size:
        raise ValueError(f"state payload has {len(payload)} bytes, expected {STATE_STRUCT.size}")
    v = STATE_STRUCT.unpack(payload)
    if v[0] != STATE_MAGIC:
        raise ValueError(f"state payload starts with {v[0]!r}, expected {STATE_MAGIC!r}")
    a = np.array(v[3:3 + 44])
    return PandaState(seq=v[1], t_ns=v[2], q=a[0:7], dq=a[7:14], T_base_flange=a[14:30].reshape(4, 4),
                      wrench_ext=a[30:36], tau_ext=a[36:43], gripper_width_m=float(a[43]),
                      mode=v[47], motion=v[48], gripper_grasped=bool(v[49]), errors=v[50])


def encode_servo(seq: int, q) -> bytes:
    return SERVO_STRUCT.pack(seq, *np.asarray(q, float).reshape(N_DOF))


def decode_servo(payload: bytes) -> tuple[int, np.ndarray]:
    if len(payload) != SERVO_STRUCT.size:
        raise ValueError(f"servo payload has {len(payload)} bytes, expected {SERVO_STRUCT.size}")
    v = SERVO_STRUCT.unpack(payload)
    return v[0], np.array(v[1:])


# --- commands ----------------------------------------------------------------------------
def encode_request(command: str, **fields) -> bytes:
    """JSON request payload; numpy arrays become lists (poses row-major)."""
    out = {k: (np.asarray(v, float).reshape(-1).tolist() if isinstance(v, np.ndarray) else v)
           for k, v in fields.items()}
    return json.dumps(out).encode()


def parse_request(command: str, payload: bytes | None) -> dict:
    """Validated request fields with defaults filled in; BadRequest names the problem."""
    if command not in COMMAND_FIELDS:
        raise BadRequest(f"unknown command {command!r}; known: {sorted(COMMAND_FIELDS)}")
    try:
        data = json.loads(payload.decode()) if payload else {}
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadRequest(f"{command}: payload is not JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise BadRequest(f"{command}: payload must be a JSON object, got {type(data).__name__}")
    spec = COMMAND_FIELDS[command]
    unknown = sorted(set(data) - set(spec))
    if unknown:
        raise BadRequest(f"{command}: unknown fields {unknown}; known: {sorted(spec)}")
    out = {}
    for name, (kind, default, _) in spec.items():
        if name not in data:
            if default is REQUIRED:
                raise BadRequest(f"{command}: field {name!r} ({kind}) is required")
            out[name] = default
        else:
            out[name] = _coerce(command, name, kind, data[name])
    return out


def _coerce(command: str, name: str, kind: str, value):
    where = f"{command}.{name}={value!r}"
    if kind.startswith("list["):
        n = int(kind[5:kind.index("]")])
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise BadRequest(f"{where}: expected {n} numbers") from exc
        if arr.size != n or not np.all(np.isfinite(arr)):
            raise BadRequest(f"{where}: expected {n} finite numbers")
        return arr
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise BadRequest(f"{where}: expected a finite number")
        return float(value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise BadRequest(f"{where}: expected true or false")
        return value
    if not isinstance(value, str):
        raise BadRequest(f"{where}: expected a string")
    return value


def ok_reply(**fields) -> bytes:
    return encode_request("reply", ok=True, **fields)


def error_reply(kind: str, message: str) -> bytes:
    return json.dumps({"kind": kind, "message": message}).encode()


# --- camera capture ----------------------------------------------------------------------
def encode_capture(t_ns: int, colour: np.ndarray, depth: np.ndarray, depth_scale: float,
                   T_base_flange: np.ndarray) -> bytes:
    h, w = depth.shape
    header = {"width": w, "height": h, "depth_scale": depth_scale, "t_ns": t_ns,
              "T_base_flange": np.asarray(T_base_flange, float).reshape(16).tolist()}
    return (json.dumps(header).encode() + b"\n" + np.ascontiguousarray(colour, np.uint8).tobytes()
            + np.ascontiguousarray(depth, "<u2").tobytes())


def decode_capture(payload: bytes) -> tuple[dict, np.ndarray, np.ndarray]:
    """(header, colour (H,W,3) uint8, depth (H,W) uint16) of a capture reply."""
    end = payload.index(b"\n")
    header = json.loads(payload[:end])
    h, w = header["height"], header["width"]
    body = memoryview(payload)[end + 1:]
    n_colour = h * w * 3
    if len(body) != n_colour + h * w * 2:
        raise ValueError(f"capture payload body has {len(body)} bytes, expected {n_colour + h * w * 2}")
    colour = np.frombuffer(body[:n_colour], np.uint8).reshape(h, w, 3).copy()
    depth = np.frombuffer(body[n_colour:], "<u2").reshape(h, w).astype(np.uint16)
    return header, colour, depth
