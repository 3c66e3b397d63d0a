"""The Contactile driver (pyserial) against the fake controller on a pty."""


import numpy as np
import pytest

from config.hand_geometry import taxel_layout
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.tactile import ContactileSensor
from perception.tactile.normalise import normaliser_for
from sim_fakes.tactile import FakeContactile, ScriptedPress
from tests.tactile_support import frame_after, frame_until


@pytest.fixture()
def rig(sim_config):
    """(sensor, fake, press, layout): a streaming, biased driver on a fake at 1000 Hz."""
    cfg = next(s for s in sim_config.tactile if s.kind == "contactile")
    cfg = cfg.model_copy(update={"transport": "serial", "baseline_samples": 20, "rate_hz": 1000})
    layout = taxel_layout(cfg, sim_config.gripper.finger)
    press = ScriptedPress(layout)
    with FakeContactile(cfg, press, seed=3) as fake:
        cfg = cfg.model_copy(update={"port": fake.port})
        sensor = ContactileSensor(cfg, sim_config.gripper.finger, normaliser_for(cfg))
        with sensor:
            sensor.start()
            yield sensor, fake, press, layout


def test_start_biases_the_controller_and_streams_at_rest(rig):
    sensor, fake, _, _ = rig
    assert b"z" in fake.commands and b"f1000" in fake.commands
    frame = frame_after(sensor, 5)
    assert frame.forces.shape == (18, 3) and frame.normalised.max() < sensor.config.tau_f
    assert sensor.health().ok and sensor.health().state == "streaming"


def test_a_press_is_a_contact_on_exactly_the_pressed_pillars(rig):
    sensor, _, press, layout = rig
    taxels = layout.pad_taxels("inner")[[0, 4]]
    press.press(taxels, 0.8)
    frame = frame_until(sensor, lambda f: f.normalised.max() >= sensor.config.tau_f)
    assert np.flatnonzero(frame.normalised >= sensor.config.tau_f).tolist() == taxels.tolist()
    assert np.allclose(frame.forces[taxels], -layout.normals[taxels] * 0.8, atol=0.02)
    press.release()
    frame_until(sensor, lambda f: f.normalised.max() < sensor.config.tau_f)


def test_rate_and_slip_commands_are_confirmed_from_the_stream(rig):
    sensor, fake, press, layout = rig
    sensor.set_rate(250)
    assert fake.rate_hz == 250 and sensor.rate_hz == 250
    with pytest.raises(ConfigError, match="not available"):
        sensor.set_rate(300)
    sensor.set_slip_detection(True)
    taxel = layout.pad_taxels("inner")[2]
    forces = np.zeros((layout.count, 3))
    forces[taxel] = -layout.normals[taxel] * 0.5 + [0.0, 0.0, 0.6]  # shear beyond the friction cone
    press._forces = forces
    frame_until(sensor, lambda f: f.normalised[taxel] >= sensor.config.tau_f)
    extras = sensor.latest_extras()
    assert extras.slip_detection and np.flatnonzero(extras.slipping).tolist() == [taxel]
    assert extras.displacement_mm.shape == (18, 3)
    sensor.set_slip_detection(False)
    assert not sensor.latest_extras().slip_detection


@pytest.mark.parametrize("fault", ["bad_checksum", "truncated", "bad_end", "nan", "out_of_range"])
def test_bad_frames_are_counted_and_never_a_contact(rig, fault):
    sensor, fake, _, _ = rig
    q = sensor.subscribe()
    before = sensor.health().counters
    fake.inject(fault, count=3)
    frame_until(sensor, lambda f: sensor.counters.corrupt - before["corrupt"] >= 3)
    frame_after(sensor, 5)
    after = sensor.health().counters
    assert after["corrupt"] - before["corrupt"] >= 3
    assert after["dropped"] == before["dropped"]  # rejected frames are corrupt, not silently lost
    while not q.empty():
        assert q.get_nowait().normalised.max() < sensor.config.tau_f
    assert sensor.reader.alive


def test_garbage_between_frames_is_skipped(rig):
    sensor, fake, _, _ = rig
    before = sensor.health().counters
    fake.inject("garbage", count=5)
    frame_until(sensor, lambda f: sensor.counters.garbage_bytes - before["garbage_bytes"] >= 5 * 37)
    after = sensor.health().counters
    assert after["garbage_bytes"] - before["garbage_bytes"] >= 5 * 37 and after["dropped"] == before["dropped"]


def test_unplugged_port_raises_on_the_next_read_and_reconnects(rig):
    sensor, fake, press, _ = rig
    fake.unplug()
    sensor.reader.thread.join(2.0)
    with pytest.raises(DeviceError, match="link lost"):
        sensor.latest()
    assert not sensor.health().ok
    with pytest.raises(DeviceError, match="cannot open"):
        sensor.reconnect()  # still unplugged
    fake.plug()
    sensor.reconnect()
    assert frame_after(sensor, 5).normalised.max() < sensor.config.tau_f


def test_a_silent_port_makes_latest_stale(rig):
    sensor, fake, _, _ = rig
    fake.streaming = False
    assert sensor.reader.wait_frame(sensor.latest().seq + 10_000, timeout_s=0.15) is None
    with pytest.raises(DeviceTimeout, match="ms old"):
        sensor.latest(0.05)


def test_global_force_and_torque_come_from_the_frame(rig):
    sensor, _, press, layout = rig
    taxels = layout.pad_taxels("inner")[[0, 8]]  # opposite corners: equal forces, no net torque about z
    press.press(taxels, 0.8)
    frame_until(sensor, lambda f: f.normalised.max() >= sensor.config.tau_f)
    extras = sensor.latest_extras()
    assert extras.global_force_n.shape == (2, 3) and extras.global_torque_nmm.shape == (2, 3)
    inner = [p.name for p in sensor.config.pads].index("inner")
    assert extras.global_force_n[inner, 2] == pytest.approx(1.6, abs=0.05)  # two pillars x 0.8 N normal
    assert abs(extras.global_force_n[1 - inner]).max() < 0.1


def test_a_bias_under_load_is_refused_with_the_fix(rig):
    sensor, _, press, layout = rig
    press.press(layout.pad_taxels("inner")[[4]], 1.0)
    frame_until(sensor, lambda f: f.normalised.max() >= sensor.config.tau_f)
    with pytest.raises(DeviceTimeout, match="unload the finger"):
        sensor.bias(samples=5, timeout_s=0.3)
