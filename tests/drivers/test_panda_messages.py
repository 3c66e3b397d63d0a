"""Panda bridge payloads: state/servo binaries, command JSON, libfranka state conversion."""

from types import SimpleNamespace

import numpy as np
import pytest

from core.transforms import from_xyz_rpy, make_T
from drivers.panda import (
    ERROR_NAMES,
    KEYS,
    MODE_CODES,
    STATE_LAYOUT,
    STATE_STRUCT,
    BadRequest,
    PandaState,
    column_major_4x4,
    command_key,
    decode_capture,
    decode_servo,
    decode_state,
    encode_capture,
    encode_servo,
    encode_state,
    error_mask,
    key,
    parse_request,
    state_from_robot_state,
)


def _state(**over) -> PandaState:
    rng = np.random.default_rng(1)
    base = dict(seq=7, t_ns=123456789, q=rng.normal(size=7), dq=rng.normal(size=7),
                T_base_flange=from_xyz_rpy([0.3, -0.1, 0.5], [0.1, 0.2, 0.3]), wrench_ext=rng.normal(size=6),
                tau_ext=rng.normal(size=7), gripper_width_m=0.042, gripper_grasped=True, mode=MODE_CODES["move"],
                motion=1, errors=error_mask(["joint_reflex", "power_limit_violation"]))
    base.update(over)
    return PandaState(**base)


def test_state_round_trips_through_its_fixed_binary_layout():
    s = _state()
    payload = encode_state(s)
    assert len(payload) == STATE_STRUCT.size == 384
    back = decode_state(payload)
    for name in ("q", "dq", "T_base_flange", "wrench_ext", "tau_ext"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    assert (back.seq, back.t_ns, back.mode, back.motion, back.errors) == (7, 123456789, 2, 1, s.errors)
    assert back.gripper_grasped and back.gripper_width_m == 0.042
    assert back.error_names == ("joint_reflex", "power_limit_violation")
    assert back.mode_name == "move" and back.motion_name == "moving"
    assert [f for f, _, _ in STATE_LAYOUT][:3] == ["magic", "seq", "t_ns"]


@pytest.mark.parametrize("payload", [b"", b"x" * 384, encode_state(_state())[:-1]])
def test_a_malformed_state_payload_is_refused(payload):
    with pytest.raises(ValueError):
        decode_state(payload)


def test_servo_setpoint_round_trips():
    seq, q = decode_servo(encode_servo(42, np.arange(7) * 0.1))
    assert seq == 42 and np.allclose(q, np.arange(7) * 0.1)


def test_requests_get_defaults_and_bad_ones_name_the_field():
    r = parse_request("move_joints", b'{"q": [0, 0, 0, -1.5, 0, 1.5, 0]}')
    assert r["speed_scale"] == 0.5 and r["timeout_s"] == 30.0 and r["q"].shape == (7,)
    assert parse_request("stop", None) == {}
    for payload, word in [(b'{}', "'q'"), (b'{"q": [1, 2]}', "7 finite"), (b'{"q": [0,0,0,0,0,0,0], "v": 1}', "'v'"),
                          (b"nope", "not JSON"), (b'{"q": [0,0,0,0,0,0,0], "speed_scale": "fast"}', "speed_scale")]:
        with pytest.raises(BadRequest, match=word):
            parse_request("move_joints", payload)
    with pytest.raises(BadRequest, match="linear"):
        parse_request("move_pose", b'{"T_base_flange": [0]*16, "linear": 1}'.replace(b"[0]*16", str([0] * 16).encode()))


def test_key_expressions_sit_under_the_prefix():
    assert key("cell/panda", "state") == "cell/panda/state"
    assert command_key("cell/panda/", "stop") == "cell/panda/cmd/stop"
    assert {"state", "servo", "alive", "cmd/move_joints", "cmd/gripper"} <= set(KEYS)


def test_libfranka_state_is_converted_at_the_edge():
    """O_T_EE and F_T_EE arrive column-major; the bridge publishes the flange pose row-major."""
    T_base_flange = from_xyz_rpy([0.4, 0.1, 0.6], [np.pi, 0.1, -0.3])
    F_T_EE = make_T(t=[0.0, 0.0, 0.1034])  # a Franka Hand's EE offset, set in Desk
    O_T_EE = T_base_flange @ F_T_EE
    errors = SimpleNamespace(**{name: name == "cartesian_reflex" for name in ERROR_NAMES})
    rs = SimpleNamespace(q=list(np.linspace(-1, 1, 7)), dq=[0.0] * 7, O_T_EE=list(O_T_EE.flatten(order="F")),
                         F_T_EE=list(F_T_EE.flatten(order="F")), O_F_ext_hat_K=[1, 2, 3, 0.1, 0.2, 0.3],
                         tau_ext_hat_filtered=[0.5] * 7, robot_mode=4, current_errors=errors)
    s = state_from_robot_state(rs, t_ns=5, motion_code=4)
    np.testing.assert_allclose(s.T_base_flange, T_base_flange, atol=1e-12)
    assert s.mode_name == "reflex" and s.error_names == ("cartesian_reflex",)
    assert s.safety_state.value == "protective_stop"
    assert np.allclose(s.wrench_ext, [1, 2, 3, 0.1, 0.2, 0.3]) and s.external_force_n == pytest.approx(np.sqrt(14))
    np.testing.assert_array_equal(column_major_4x4(np.arange(16))[:, 0], [0, 1, 2, 3])


def test_capture_payload_round_trips():
    colour = np.random.default_rng(0).integers(0, 255, (6, 8, 3), dtype=np.uint8)
    depth = np.arange(48, dtype=np.uint16).reshape(6, 8)
    header, c, d = decode_capture(encode_capture(9, colour, depth, 1000.0, np.eye(4)))
    assert header["t_ns"] == 9 and header["depth_scale"] == 1000.0
    np.testing.assert_array_equal(c, colour)
    np.testing.assert_array_equal(d, depth)
