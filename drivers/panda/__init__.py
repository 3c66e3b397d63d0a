"""The Franka Panda behind its Zenoh bridge: the supervisor's client, the bridge process core and its backends."""

from core.exports import lazy_exports

_EXPORTS = {
    "PandaBackend": "backend",
    "Unsupported": "backend",
    "BridgeOptions": "bridge",
    "PandaBridge": "bridge",
    "BridgeEnvelope": "bridge_limits",
    "check_listen_policy": "bridge_security",
    "access_control": "bridge_security",
    "PandaZenoh": "client",
    "ERROR_NAMES": "keys",
    "KEYS": "keys",
    "MODE_CODES": "keys",
    "STATE_LAYOUT": "keys",
    "command_key": "keys",
    "key": "keys",
    "supervisor_key": "keys",
    "INSTALL_HINT": "libfranka_backend",
    "LibfrankaBackend": "libfranka_backend",
    "column_major_4x4": "libfranka_state",
    "state_from_robot_state": "libfranka_state",
    "BadRequest": "messages",
    "PandaState": "messages",
    "STATE_STRUCT": "messages",
    "decode_capture": "messages",
    "decode_servo": "messages",
    "decode_state": "messages",
    "encode_capture": "messages",
    "encode_request": "messages",
    "encode_servo": "messages",
    "encode_state": "messages",
    "error_mask": "messages",
    "parse_request": "messages",
    "Busy": "motion",
    "JointMotionGenerator": "motion",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
