"""XELA through the vendor server's WebSocket JSON stream (websocket-client vs a websockets server)."""

import json

import numpy as np
import pytest

from config.hand_geometry import taxel_layout
from core.errors import DeviceError
from drivers.tactile import XelaServerSensor, parse_server_message, xela_sensor
from perception.tactile.normalise import normaliser_for
from sim_fakes.tactile import FakeXelaServer, ScriptedPress
from tests.tactile_support import frame_after, frame_until


def _message(seq=5, taxels=2, data="8000,8001,8002,7FFF,8000,FFFF", key="1"):
    return json.dumps({"message": seq, "time": 1.5, "sensors": 1,
                       key: {"sensor": key, "model": "uSPa46", "taxels": taxels, "data": data,
                             "calibrated": [0.0] * 3 * taxels}})


def test_server_messages_parse_into_counts():
    m = parse_server_message(_message(), "1", 2)
    assert m.status == "sample" and m.seq == 5
    assert m.values.tolist() == [[0x8000, 0x8001, 0x8002], [0x7FFF, 0x8000, 0xFFFF]] and m.valid.all()
    assert parse_server_message(json.dumps({"message": "Welcome"}), "1", 2).status == "welcome"
    assert parse_server_message(_message(key="2"), "1", 2).status == "other"
    bad_hex = parse_server_message(_message(data="8000,XYZ0,8002,7FFF,8000,1FFFF"), "1", 2)
    assert bad_hex.status == "sample" and bad_hex.valid.tolist() == [False, False]
    for text in ("{not json", "[1, 2]", _message(taxels=3), _message(data="8000,8000"), _message(seq="7")):
        assert parse_server_message(text, "1", 2).status == "corrupt"


@pytest.fixture()
def rig(sim_config):
    cfg = next(s for s in sim_config.tactile if s.kind == "xela")
    cfg = cfg.model_copy(update={"baseline_samples": 10, "rate_hz": 100})
    layout = taxel_layout(cfg, sim_config.gripper.finger)
    press = ScriptedPress(layout)
    with FakeXelaServer(cfg, press, seed=2) as server:
        cfg = cfg.model_copy(update={"transport": "websocket", "websocket_url": server.url})
        sensor = xela_sensor(cfg, sim_config.gripper.finger, normaliser_for(cfg))
        with sensor:
            sensor.start()
            yield sensor, server, press, layout


def test_press_through_the_server_is_a_contact_on_those_taxels(rig):
    sensor, _, press, layout = rig
    assert isinstance(sensor, XelaServerSensor)
    taxels = layout.pad_taxels("tip")[:2]
    press.press(taxels, 0.3)
    frame = frame_until(sensor, lambda f: f.normalised.max() >= sensor.config.tau_f)
    assert np.flatnonzero(frame.normalised >= sensor.config.tau_f).tolist() == taxels.tolist()


@pytest.mark.parametrize("fault", ["bad_json", "wrong_count", "bad_hex"])
def test_bad_messages_are_counted_and_never_a_contact(rig, fault):
    sensor, server, _, _ = rig
    q = sensor.subscribe()
    before = sensor.health().counters
    server.inject(fault, count=2)
    frame_until(sensor, lambda f: sensor.counters.corrupt - before["corrupt"] >= 2)
    frame_after(sensor, 3)
    after = sensor.health().counters
    assert after["corrupt"] - before["corrupt"] == 2 and after["dropped"] == before["dropped"]
    while not q.empty():
        assert q.get_nowait().normalised.max() < sensor.config.tau_f


def test_server_restart_raises_and_reconnects(rig):
    sensor, server, _, _ = rig
    server.drop_clients()
    sensor.reader.thread.join(2.0)
    with pytest.raises(DeviceError, match="xela_server"):
        sensor.latest()
    sensor.reconnect()
    assert frame_after(sensor).normalised.max() < sensor.config.tau_f


def test_no_server_is_a_device_error_with_a_hint(sim_config):
    cfg = next(s for s in sim_config.tactile if s.kind == "xela")
    cfg = cfg.model_copy(update={"transport": "websocket", "websocket_url": "ws://127.0.0.1:9"})
    with pytest.raises(DeviceError, match="start xela_server"):
        xela_sensor(cfg, sim_config.gripper.finger, normaliser_for(cfg)).connect()
