"""Robotiq Modbus RTU at the byte level: CRC, the known frames on the wire, status decoding."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.gripper import (
    RobotiqGripper,
    crc16,
    crc_ok,
    decode_status,
    parse_read_response,
    position_to_width,
    read_request,
    scale_to_byte,
    width_to_position,
    with_crc,
    write_request,
)
from drivers.interfaces import ObjectDetection
from sim_fakes.gripper import FakeRobotiq

ACTIVATE = bytes.fromhex("09 10 03 E8 00 03 06 01 00 00 00 00 00 72 E1")
RESET = bytes.fromhex("09 10 03 E8 00 03 06 00 00 00 00 00 00 73 30")
STATUS_POLL = bytes.fromhex("09 03 07 D0 00 01 85 CF")
CLOSE_FULL = bytes.fromhex("09 10 03 E8 00 03 06 09 00 00 FF FF FF 42 29")
FUZZ = settings(derandomize=True, max_examples=200, deadline=None)


def test_known_frames_and_crc():
    assert write_request(9, 0x03E8, [0x0100, 0x0000, 0x0000]) == ACTIVATE
    assert read_request(9, 0x03, 0x07D0, 1) == STATUS_POLL
    assert write_request(9, 0x03E8, [0x0900, 0x00FF, 0xFFFF]) == CLOSE_FULL
    assert crc16(b"123456789") == 0x4B37  # the CRC-16/MODBUS check value
    assert all(crc_ok(f) for f in (ACTIVATE, RESET, STATUS_POLL, CLOSE_FULL))
    reply = with_crc(bytes([9, 3, 6, 0xB9, 0, 0, 0xFF, 0xBD, 0x05]))
    assert parse_read_response(reply, 9, 3, 3) == [0xB900, 0x00FF, 0xBD05]
    assert parse_read_response(reply[:-1] + bytes([reply[-1] ^ 1]), 9, 3, 3) is None


def test_the_driver_puts_exactly_the_known_frames_on_the_wire(sim_config):
    with FakeRobotiq(sim_config.gripper, time_scale=50.0) as fake:
        g = RobotiqGripper(sim_config.gripper.model_copy(update={"port": fake.port}))
        with g:
            g.activate()
            assert fake.requests[:3] == [RESET, ACTIVATE, STATUS_POLL]
            fake.requests.clear()
            g.move(0.0, sim_config.gripper.max_speed_m_s, sim_config.gripper.max_force_n, wait=False)
            assert CLOSE_FULL in fake.requests


def test_status_bytes_decode():
    # gACT, gGTO, gSTA = 3, gOBJ = 2 (contact while closing); fault 0; gPR 0xFF; gPO 0xBD; gCU 5
    s = decode_status(bytes([0xB9, 0, 0, 0xFF, 0xBD, 0x05]), 0.140, 7)
    assert s.activated and s.object_detection == ObjectDetection.CONTACT_CLOSING and s.object_detected
    assert s.width_m == pytest.approx(0.140 * (1 - 0xBD / 255)) and s.current_a == pytest.approx(0.05)
    s = decode_status(bytes([0x11, 0, 0x0E, 0, 0, 0]), 0.140, 7)  # activating, overcurrent
    assert not s.activated and s.fault_code == 0x0E and "overcurrent" in s.fault_text
    assert decode_status(bytes([0xF9, 0, 0, 0, 0, 0]), 0.140, 0).object_detection == ObjectDetection.AT_POSITION


def test_position_speed_and_force_mapping():
    assert width_to_position(0.140, 0.140) == 0 and width_to_position(0.0, 0.140) == 255
    assert position_to_width(width_to_position(0.07, 0.140), 0.140) == pytest.approx(0.07, abs=0.14 / 255)
    assert scale_to_byte(0.25, 0.03, 0.25) == 255 and scale_to_byte(0.0, 0.03, 0.25) == 0
    assert scale_to_byte(10.0, 10.0, 125.0) == 0


@FUZZ
@given(st.binary(min_size=0, max_size=8))
def test_any_status_bytes_decode_without_raising(data):
    s = decode_status(data, 0.140, 0)
    assert 0.0 <= s.width_m <= 0.140 and s.object_detection in ObjectDetection


@FUZZ
@given(st.binary(min_size=4, max_size=20), st.integers(0, 159), st.integers(1, 255))
def test_a_corrupted_byte_never_passes_the_crc(body, position, flip):
    frame = bytearray(with_crc(body))
    frame[position % len(frame)] ^= flip  # CRC-16 catches every error burst up to 16 bits
    assert crc_ok(with_crc(body)) and not crc_ok(bytes(frame))


@FUZZ
@given(st.binary(max_size=200))
def test_the_fake_slave_never_answers_garbage(sim_config, data):
    fake = FakeRobotiq(sim_config.gripper)
    try:
        sent = []
        fake.peer.write = sent.append
        fake.on_bytes(data)
        for request, reply in zip(fake.requests, sent):
            assert crc_ok(request) and crc_ok(reply)
        assert len(sent) <= len(fake.requests)
    finally:
        fake.peer.close()
