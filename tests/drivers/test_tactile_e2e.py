"""End to end: a box in the simulated world presses the outer XELA pad; the fake board turns the
simulated forces into slcan bytes; the real driver (python-can over a pty) decodes them; perception
places the contacts in the world from the UR5 tool pose, the gripper mount and the jaw opening."""

import time

import numpy as np
import pytest

from config.hand_geometry import T_gripper_finger, taxel_layout
from core.transforms import from_xyz_rpy, make_T
from drivers.tactile import XelaCanSensor
from perception.tactile.contacts import world_contacts
from perception.tactile.normalise import normaliser_for
from sim_fakes.tactile import FakeXelaSlcan
from sim_fakes.world import SimClock, SimObject, SimTactileSensor, World, make_shape

OPENING_M = 0.10
PENETRATION_M = 0.00015  # light: the elastomer's spread stays below tau_f on the taxels beside the box
# box frame in the finger frame: box x = finger x, box y = finger z, box z (its height) = finger -y
R_FINGER_BOX = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@pytest.fixture()
def cell(sim_config):
    cfg = next(s for s in sim_config.tactile if s.kind == "xela")
    cfg = cfg.model_copy(update={"transport": "can", "baseline_samples": 10})
    finger = sim_config.gripper.finger
    T_world_tool0 = from_xyz_rpy([0.05, -0.10, 0.35], [np.pi, 0.0, 0.4])  # the UR5 flange, tool pointing down
    T_tool0_gripper = sim_config.ur5.T_tool0_gripper.matrix()
    T_world_finger = T_world_tool0 @ T_tool0_gripper @ T_gripper_finger(sim_config.gripper, cfg.finger, OPENING_M)
    layout = taxel_layout(cfg, finger)
    pitch = cfg.pads[0].pitch_m
    # rows 1..3 and cols 1..2 of the outer pad: box edges halfway between taxels
    shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=2 * pitch, size_y=3 * pitch,
                       size_z=0.02)
    centre = [0.0, -finger.thickness + PENETRATION_M, -0.5 * pitch]
    T_world_box = T_world_finger @ make_T(R_FINGER_BOX, centre)
    away = make_T(np.eye(3), [0.0, 0.0, -5.0])
    world = World([SimObject("probe", "target", shape, "opaque", np.ones(3), away)])
    sim = SimTactileSensor(cfg, finger, world, lambda: T_world_finger, SimClock(), noise_n=0.0)
    return dict(cfg=cfg, layout=layout, world=world, sim=sim, T_world_box=T_world_box, T_world_tool0=T_world_tool0,
                T_tool0_gripper=T_tool0_gripper)


def test_press_on_the_outer_xela_pad_gives_contacts_on_exactly_those_taxels_within_1_mm(cell, sim_config):
    layout, cfg = cell["layout"], cell["cfg"]
    outer = layout.pad_taxels("outer")
    rows, cols = layout.grid_index[outer].T
    expected = outer[(rows >= 1) & (rows <= 3) & (cols >= 1) & (cols <= 2)]
    with FakeXelaSlcan(cfg, cell["sim"].contact_forces, seed=5) as fake:
        cfg = cfg.model_copy(update={"port": fake.port})
        with XelaCanSensor(cfg, sim_config.gripper.finger, normaliser_for(cfg), slcan_settle_s=0.0) as sensor:
            sensor.start()  # baseline with the box far away
            cell["world"].set_pose("probe", cell["T_world_box"])
            frame, deadline = sensor.latest(), time.monotonic() + 2.0
            while frame.normalised.max() < cfg.tau_f:  # the first sample taken after the box arrived
                frame = sensor.reader.wait_frame(frame.seq, max(0.0, deadline - time.monotonic()))
                assert frame is not None, "the press never showed up"
    contacts = world_contacts(frame.forces, frame.normalised, layout, T_world_tool0=cell["T_world_tool0"],
                              T_tool0_gripper=cell["T_tool0_gripper"], gripper=sim_config.gripper,
                              opening_m=OPENING_M, tau_f=cfg.tau_f, t_ns=frame.t_ns)
    assert contacts.taxels.tolist() == expected.tolist()
    truth, _ = cell["sim"].world_taxels()
    assert np.abs(contacts.points - truth[expected]).max() < 1e-3
    # 2000 N/m x depth on a covered taxel; the edge and corner ones lose what the kernel spreads past the box
    full = 2000.0 * PENETRATION_M
    assert np.all((contacts.forces_n > 0.6 * full) & (contacts.forces_n < 1.05 * full))
    assert contacts.sensor == "xela" and contacts.t_ns == frame.t_ns
