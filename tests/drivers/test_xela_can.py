"""XELA over raw CAN: payload layout, sample assembly, and the driver through python-can
(slcan over a pty, and the virtual bus) against the fake board."""


import numpy as np
import pytest

from config.hand_geometry import taxel_layout
from core.errors import DeviceError
from drivers.tactile import FrameCounters, TaxelAssembler, XelaCanSensor, decode_taxel_payload, taxel_index, xela_sensor
from perception.tactile.normalise import normaliser_for
from sim_fakes.tactile import FakeXelaSlcan, FakeXelaVirtual, ScriptedPress, taxel_payload
from tests.tactile_support import frame_after, frame_until


def test_taxel_payload_layout_is_byte_exact():
    data = bytes.fromhex("07" "8123" "7F00" "9ABC" "00")
    assert decode_taxel_payload(data) == (0x8123, 0x7F00, 0x9ABC)
    assert taxel_payload((0x8123, 0x7F00, 0x9ABC), 7) == data
    assert decode_taxel_payload(bytes.fromhex("00FA0080008000")) is None  # byte 1 >= 250: invalid
    assert decode_taxel_payload(bytes.fromhex("0080008000")) is None  # too short
    assert taxel_index(0x710, 46) == 0 and taxel_index(0x73D, 46) == 45
    assert taxel_index(0x73E, 46) is None and taxel_index(0x201, 46) is None


def test_assembler_emits_only_complete_samples():
    counters = FrameCounters()
    asm = TaxelAssembler(3, counters)
    assert asm.add(0, (1, 2, 3)) is None and asm.add(1, (4, 5, 6)) is None
    values, valid = asm.add(2, None)  # invalid taxel: sample published, taxel marked
    assert values[:2].tolist() == [[1, 2, 3], [4, 5, 6]] and valid.tolist() == [True, True, False]
    asm.add(0, (1, 1, 1))
    assert asm.add(2, (1, 1, 1)) is None  # taxel 1 never came
    assert counters.dropped == 1
    asm.add(0, (1, 1, 1))
    asm.add(0, (2, 2, 2))  # a restart mid-sample
    asm.add(1, (2, 2, 2))
    assert asm.add(2, (2, 2, 2))[0][0].tolist() == [2, 2, 2] and counters.dropped == 2


@pytest.fixture(params=["slcan", "virtual"])
def rig(request, sim_config):
    """(sensor, fake, press, layout) streaming through one python-can interface."""
    cfg = next(s for s in sim_config.tactile if s.kind == "xela")
    cfg = cfg.model_copy(update={"transport": "can", "baseline_samples": 10, "rate_hz": 100})
    layout = taxel_layout(cfg, sim_config.gripper.finger)
    press = ScriptedPress(layout)
    if request.param == "slcan":
        fake = FakeXelaSlcan(cfg, press, seed=1)
        cfg = cfg.model_copy(update={"port": fake.port})
    else:
        channel = f"xela-test-{id(press)}"
        fake = FakeXelaVirtual(cfg, press, channel, seed=1)
        cfg = cfg.model_copy(update={"can_interface": "virtual", "can_channel": channel})
    with fake:
        sensor = xela_sensor(cfg, sim_config.gripper.finger, normaliser_for(cfg), slcan_settle_s=0.0)
        with sensor:
            sensor.start()
            yield sensor, fake, press, layout


def test_start_frame_opens_the_stream(rig):
    sensor, fake, _, _ = rig
    assert isinstance(sensor, XelaCanSensor) and fake.streaming
    if isinstance(fake, FakeXelaSlcan):
        assert fake.host_lines[:4] == [b"C", b"S8", b"", b"O"] and b"t20120700" in fake.host_lines
    assert frame_after(sensor).normalised.max() < sensor.config.tau_f


def test_a_press_on_the_outer_pad_is_a_contact_on_exactly_those_taxels(rig):
    sensor, _, press, layout = rig
    taxels = layout.pad_taxels("outer")[[1, 2, 5, 6]]
    press.press(taxels, 0.4)
    frame = frame_until(sensor, lambda f: f.normalised.max() >= sensor.config.tau_f)
    assert np.flatnonzero(frame.normalised >= sensor.config.tau_f).tolist() == taxels.tolist()
    assert np.allclose(frame.forces[taxels], -layout.normals[taxels] * 0.4, atol=0.02)


def test_bad_can_input_is_counted_and_never_a_contact(rig):
    sensor, fake, _, _ = rig
    kinds = ["invalid", "drop_taxel"] + (["bad_line", "garbage"] if isinstance(fake, FakeXelaSlcan) else [])
    q = sensor.subscribe()
    before = sensor.health().counters
    for kind in kinds:
        fake.inject(kind)
    bad_lines = 2 if isinstance(fake, FakeXelaSlcan) else 0
    c = sensor.counters
    # the invalid marker (+ the unparsable lines) are corrupt; the taxel frame that never came is dropped
    frame_until(sensor, lambda f: c.corrupt - before["corrupt"] >= 1 + bad_lines and c.dropped - before["dropped"] >= 1)
    frame_after(sensor, 3)
    while not q.empty():
        assert q.get_nowait().normalised.max() < sensor.config.tau_f
    assert sensor.reader.alive


@pytest.mark.parametrize("rig", ["slcan"], indirect=True)  # a virtual bus has no cable to pull
def test_unplugged_adapter_raises_and_reconnects(rig):
    sensor, fake, _, _ = rig
    fake.unplug()
    sensor.reader.thread.join(2.0)
    with pytest.raises(DeviceError, match="CAN link lost"):
        sensor.latest()
    fake.plug()
    fake.streaming = False  # the board needs a new start frame after a power cycle
    sensor.reconnect()
    assert fake.streaming and frame_after(sensor).normalised.max() < sensor.config.tau_f
