"""Fuzzing the XELA parsers: nothing raises, nothing invalid becomes a sample."""

import json

import can
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.tactile import XelaCanSensor, decode_taxel_payload, parse_server_message
from perception.tactile.normalise import normaliser_for
from sim_fakes.tactile import taxel_payload

FUZZ = settings(derandomize=True, max_examples=150, deadline=None)
JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4),
                    max_leaves=20)


@FUZZ
@given(st.binary(max_size=9))
def test_taxel_payload_decoding_never_raises(data):
    result = decode_taxel_payload(data)
    if len(data) < 7 or data[1] >= 250:
        assert result is None
    else:
        assert result == tuple(int.from_bytes(data[i:i + 2], "big") for i in (1, 3, 5))


@FUZZ
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200), JSON.map(json.dumps),
                 st.dictionaries(st.sampled_from(["message", "1", "2"]), JSON, max_size=3).map(json.dumps)))
def test_server_message_parsing_never_raises(text):
    m = parse_server_message(text, "1", 4)
    assert m.status in ("sample", "welcome", "other", "corrupt")
    if m.status == "sample":
        assert m.values.shape == (4, 3) and m.valid.shape == (4,)


@pytest.fixture(scope="module")
def loop_sensor(sim_config_module):
    """A XELA driver whose slcan bus runs over pyserial's loop://: what we write, it reads."""
    cfg = next(s for s in sim_config_module.tactile if s.kind == "xela")
    cfg = cfg.model_copy(update={"transport": "can", "can_channel": "loop://"})
    sensor = XelaCanSensor(cfg, sim_config_module.gripper.finger, normaliser_for(cfg), slcan_settle_s=0.0)
    with sensor:
        yield sensor


@pytest.fixture(scope="module")
def sim_config_module():
    from config.loader import load_config, shipped_path

    return load_config(shipped_path("sim"))


def _sample_lines(n: int) -> bytes:
    return b"".join(b"t%03X8%s\r" % (0x710 + i, taxel_payload((0x8000 + i, 0x8000, 0x8000), 0).hex().upper().encode())
                    for i in range(n))


def _drain(sensor) -> list:
    """Read until loop:// and the bus's line buffer are empty (a None alone may just mean 'a line
    that was not a sample')."""
    samples, port = [], sensor._bus.serialPortOrig
    while port.in_waiting or b"\r" in sensor._bus._buffer or b"\a" in sensor._bus._buffer:
        sample = sensor._read_sample(0.0)
        if sample is not None:
            samples.append(sample)
    return samples


@FUZZ
@given(st.binary(max_size=300))
def test_slcan_garbage_through_python_can_never_raises_nor_forges_a_sample(loop_sensor, garbage):
    loop_sensor._bus.flush()  # nothing left over from the previous example
    port = loop_sensor._bus.serialPortOrig
    n = loop_sensor.layout.count
    port.write(garbage + b"\r" + _sample_lines(n))
    for sample in _drain(loop_sensor):  # only the genuine sample may come out, whole
        assert sample.values[:, 0].tolist() == [0x8000 + i for i in range(n)]
        assert np.all(sample.values[:, 1:] == 0x8000)


@FUZZ
@given(st.integers(0, 0x7FF), st.binary(max_size=8), st.booleans(), st.booleans(), st.booleans())
def test_any_can_message_decodes_without_raising(loop_sensor, can_id, data, error, remote, extended):
    msg = can.Message(arbitration_id=can_id, data=data, is_error_frame=error, is_remote_frame=remote,
                      is_extended_id=extended, check=False)
    loop_sensor._decode(msg)


def test_a_clean_sample_comes_through_loop(loop_sensor):
    loop_sensor._bus.flush()
    loop_sensor._bus.serialPortOrig.write(_sample_lines(loop_sensor.layout.count))
    (sample,) = _drain(loop_sensor)
    assert sample.valid.all() and sample.values[5, 0] == 0x8005
