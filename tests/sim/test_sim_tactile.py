"""Fake fingers: pressure spread over the taxels by the elastomer, saturation, shear, and
readings in device units through the drivers' own TaxelNormaliser, with baseline and drift."""

import numpy as np
import pytest

from config.hand_geometry import taxel_layout
from core.transforms import apply, make_T
from perception.tactile.normalise import TaxelNormaliser
from sim_fakes.world import SimClock, SimTactileSensor
from tests.sim_helpers import box_object, world_with

BOX = (0.10, 0.10, 0.10)  # stands on the table, x and y in [-0.05, 0.05], top at z = 0.10
PAD_DOWN = np.column_stack([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])  # finger axes in world: outer pad faces down
CLEAR = make_T(PAD_DOWN, [0.0, 0.0, 0.5])


class Pose:
    def __init__(self, T):
        self.T = T

    def __call__(self):
        return self.T


def _sensor(sim_config, index, world, pose, clock=None, seed=7):
    cfg = sim_config.tactile[index]
    sim = sim_config.simulation
    sensor = SimTactileSensor(cfg, sim_config.gripper.finger, world, pose, clock or SimClock(),
                              stiffness_n_per_m=sim.taxel_stiffness_n_per_m, noise_n=sim.taxel_noise_n, seed=seed,
                              model=sim.taxels)
    sensor.connect()
    sensor.start()
    sensor.bias(samples=20)
    return sensor


def _pad_on(sim_config, x, depth):
    """The outer pad face down on the box top at world x, ``depth`` into it."""
    return make_T(PAD_DOWN, [x, 0.0, BOX[2] + sim_config.gripper.finger.thickness - depth])


@pytest.mark.parametrize("index", [0, 1])  # XELA and Contactile fingers
def test_flat_press_loads_the_covered_taxels_by_stiffness_times_depth(sim_config, index):
    layout = taxel_layout(sim_config.tactile[index], sim_config.gripper.finger)
    outer = layout.pad_taxels("outer")
    pose = Pose(CLEAR)
    sensor = _sensor(sim_config, index, world_with(box_object("box", BOX, (0.0, 0.0))), pose)
    depth = 0.0005
    pose.T = _pad_on(sim_config, 0.05, depth)  # the box edge (world x = 0.05) cuts the pad in half
    frame = sensor.latest()
    x = apply(pose.T, layout.positions)[:, 0]
    deep_inside = outer[x[outer] < 0.05 - 0.0062]  # 2.5 kernel sigmas from the edge
    far_outside = outer[x[outer] > 0.05 + 0.0062]
    assert len(deep_inside) and len(far_outside)
    k = sim_config.simulation.taxel_stiffness_n_per_m
    f_world = frame.forces @ pose.T[:3, :3].T
    np.testing.assert_allclose(f_world[deep_inside, 2], k * depth, rtol=0.2)  # into the finger: world +z
    assert frame.normalised[far_outside].max() < 1.1
    assert frame.normalised[deep_inside].min() >= 1.1


def test_a_thin_rod_between_taxel_rows_is_felt(sim_config):
    layout = taxel_layout(sim_config.tactile[0], sim_config.gripper.finger)
    outer = layout.pad_taxels("outer")
    pitch = sim_config.tactile[0].pads[0].pitch_m
    rows_z = np.unique(layout.positions[outer, 2])
    between = 0.5 * (rows_z[2] + rows_z[3])  # finger z halfway between two taxel rows
    rod = box_object("rod", (0.002, 0.06, 0.002), (0.0, 0.0))  # 2 mm square rod along world y on the table
    pose = Pose(CLEAR)
    sensor = _sensor(sim_config, 0, world_with(rod), pose)
    pose.T = make_T(PAD_DOWN, [-between, 0.0, 0.002 + sim_config.gripper.finger.thickness - 0.001])
    taxel_x = apply(pose.T, layout.positions[outer])[:, 0]
    assert np.abs(taxel_x).min() > pitch / 2 - 1e-4  # no taxel lies on the rod: the old model read 0 N
    assert sensor.latest().normalised[outer].max() >= sim_config.tactile[0].tau_f


def test_a_finger_side_face_inside_a_box_is_felt(sim_config):
    pose = Pose(CLEAR)
    sensor = _sensor(sim_config, 0, world_with(box_object("box", BOX, (0.0, 0.0))), pose)
    finger = sim_config.gripper.finger
    # The finger upright beside the box, its x side face (width / 2 out) 2 mm inside the box's +x face.
    R = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])
    pose.T = make_T(R, [0.05 + finger.width / 2 - 0.002, 0.0, 0.05])
    assert sensor.latest().normalised.max() >= sim_config.tactile[0].tau_f


@pytest.mark.parametrize("index, limit", [(0, 3.0), (1, 15.0)])
def test_taxel_force_saturates_at_the_sensor_limit(sim_config, index, limit):
    pose = Pose(CLEAR)
    sensor = _sensor(sim_config, index, world_with(box_object("box", (0.3, 0.3, 0.1), (0.0, 0.0))), pose)
    pose.T = make_T(PAD_DOWN, [0.0, 0.0, 0.1 + sim_config.gripper.finger.thickness - 0.008])  # 8 mm deep
    forces = np.linalg.norm(sensor.contact_forces(), axis=1)
    assert forces.max() <= limit
    assert forces.max() > 0.75 * limit  # 16 N of load in: F_sat tanh(16 / F_sat)


def test_readings_go_through_the_drivers_normaliser_in_device_units(sim_config):
    pose = Pose(CLEAR)
    xela = _sensor(sim_config, 0, world_with(), pose)
    assert type(xela.normaliser) is TaxelNormaliser
    raw = xela.raw_reading()
    assert np.all(np.abs(raw - 0x8000) < 3000) and np.ptp(raw) > 100  # counts near 0x8000, per-taxel offsets
    forces, normalised = xela.normaliser(raw)
    assert normalised.max() < 1.1 and np.abs(forces).max() < 0.1


def test_baseline_drifts_in_simulated_time_until_rebiased(sim_config):
    clock = SimClock()
    xela = _sensor(sim_config, 0, world_with(), Pose(CLEAR), clock=clock)
    assert xela.latest().normalised.max() < 1.1
    clock.advance(3600.0)  # an hour without a new baseline
    assert xela.latest().normalised.max() >= 1.1  # drift alone now reads as contact
    xela.bias(samples=20)
    assert xela.latest().normalised.max() < 1.1


def test_unloaded_finger_stays_at_rest(sim_config):
    sensor = _sensor(sim_config, 0, world_with(box_object("box", BOX, (0.0, 0.0))), Pose(CLEAR))
    values = np.stack([sensor.latest().normalised for _ in range(50)])
    assert values.max() < 1.1 and abs(values.mean() - 1.0) < 0.05


def test_bias_under_load_is_refused(sim_config):
    from core.errors import DeviceError

    pose = Pose(CLEAR)
    sensor = _sensor(sim_config, 0, world_with(box_object("box", BOX, (0.0, 0.0))), pose)
    pose.T = _pad_on(sim_config, 0.0, 0.002)
    with pytest.raises(DeviceError, match="cannot bias while a taxel is loaded"):
        sensor.bias(samples=5)


def test_latest_before_start_is_refused(sim_config):
    from core.errors import DeviceTimeout

    sensor = _sensor(sim_config, 0, world_with(), Pose(CLEAR))
    sensor.stop()
    with pytest.raises(DeviceTimeout, match="not streaming"):
        sensor.latest()
