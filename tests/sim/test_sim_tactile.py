"""Fake fingers: pressing a finger into a box raises exactly the touching taxels."""

import numpy as np
import pytest

from config.hand_geometry import taxel_layout
from core.transforms import apply, make_T
from sim_fakes.world import SimClock, SimTactileSensor
from tests.sim_helpers import box_object, world_with

BOX = (0.10, 0.10, 0.10)  # stands on the table, x and y in [-0.05, 0.05], top at z = 0.10
PRESS_M = 0.002
PAD_DOWN = np.column_stack([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])  # finger axes in world


def _sensor(sim_config, index, T_world_finger):
    cfg = sim_config.tactile[index]
    world = world_with(box_object("box", BOX, (0.0, 0.0)))
    sensor = SimTactileSensor(cfg, sim_config.gripper.finger, world, lambda: T_world_finger, SimClock(),
                              stiffness_n_per_m=sim_config.simulation.taxel_stiffness_n_per_m,
                              noise_n=sim_config.simulation.taxel_noise_n, seed=7)
    sensor.connect()
    sensor.start()
    return sensor


@pytest.mark.parametrize("index", [0, 1])  # XELA and Contactile fingers
def test_press_raises_exactly_touching_taxels(sim_config, index):
    layout = taxel_layout(sim_config.tactile[index], sim_config.gripper.finger)
    outer = layout.pad_taxels("outer")
    # Outer pad face down on the box top (finger -y -> world -z, finger z -> world x),
    # PRESS_M deep, with the box edge (world x = 0.05) cutting the pad in half.
    T = make_T(PAD_DOWN, [0.05, 0.0, BOX[2] + sim_config.gripper.finger.thickness - PRESS_M])
    sensor = _sensor(sim_config, index, T)
    frame = sensor.latest()
    world_pos = apply(T, layout.positions)
    inside_box = (np.abs(world_pos[:, 0]) < BOX[0] / 2) & (np.abs(world_pos[:, 1]) < BOX[1] / 2) \
        & (world_pos[:, 2] < BOX[2])
    expected = set(np.flatnonzero(inside_box))
    assert expected and expected < set(outer)  # a real partial press of the outer pad
    touching = set(np.flatnonzero(frame.normalised >= sim_config.tactile[index].tau_f))
    assert touching == expected
    assert frame.normalised[sorted(set(range(layout.count)) - expected)].max() < 1.1
    # Force on the sensor points into the finger (world +z here), magnitude k * depth.
    f_world = frame.forces[sorted(expected)] @ T[:3, :3].T
    k = sim_config.simulation.taxel_stiffness_n_per_m
    np.testing.assert_allclose(f_world[:, 2], k * PRESS_M, atol=0.05)


def test_unloaded_finger_stays_at_rest(sim_config):
    sensor = _sensor(sim_config, 0, make_T(np.eye(3), [0.0, 0.0, 0.5]))
    sensor.bias(samples=20)
    values = np.stack([sensor.latest().normalised for _ in range(50)])
    assert values.max() < 1.1 and abs(values.mean() - 1.0) < 0.05


def test_bias_under_load_is_refused(sim_config):
    from core.errors import DeviceError

    sensor = _sensor(sim_config, 0, make_T(PAD_DOWN, [0.0, 0.0, BOX[2] + sim_config.gripper.finger.thickness - PRESS_M]))
    with pytest.raises(DeviceError, match="cannot bias while a taxel is loaded"):
        sensor.bias(samples=5)


def test_latest_before_start_is_refused(sim_config):
    from core.errors import DeviceTimeout

    sensor = _sensor(sim_config, 0, np.eye(4))
    sensor.stop()
    with pytest.raises(DeviceTimeout, match="not streaming"):
        sensor.latest()
