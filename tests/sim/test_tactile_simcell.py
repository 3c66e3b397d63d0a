"""The simulated cell behind its protocol fakes: the real gripper and tactile drivers grasp a
simulated box, and the squeezed finger's taxels report it."""

import time

import numpy as np
import pytest

from core.transforms import make_T
from drivers.gripper import RobotiqGripper
from drivers.interfaces import ObjectDetection
from drivers.tactile import ContactileSensor, xela_sensor
from perception.tactile.normalise import normaliser_for
from sim_fakes.protocol_cell import ProtocolCell
from sim_fakes.world import SimObject, make_shape

BOX_WIDTH_M = 0.040
OFFSET_M = 0.0005  # towards the left finger: it touches first and is 2 x 0.5 mm deep when the right one arrives


@pytest.fixture()
def cell(sim_config):
    from sim_fakes.world import SimCell

    config = sim_config.model_copy(deep=True)
    for s in config.tactile:
        s.baseline_samples = 10
    config.gripper.modbus_timeout_s = 0.5  # the fakes share this process and query the world
    with SimCell(config) as sim:
        yield sim


def _until(sensor, predicate, timeout_s=2.0):
    # the fakes stream from this process (world queries of ms each): a frame may be > 100 ms late here
    frame, deadline = sensor.latest(max_age_s=0.5), time.monotonic() + timeout_s
    while not predicate(frame):
        frame = sensor.reader.wait_frame(frame.seq, max(0.0, deadline - time.monotonic()))
        assert frame is not None, "no frame satisfied the condition in time"
    return frame


def test_a_grasp_in_the_simulated_cell_through_the_real_drivers(cell):
    with ProtocolCell(cell, time_scale=5.0) as fakes:
        config = fakes.config()
        xela_cfg, ct_cfg = config.tactile
        finger = config.gripper.finger
        with RobotiqGripper(config.gripper) as gripper, \
                xela_sensor(xela_cfg, finger, normaliser_for(xela_cfg), slcan_settle_s=0.0) as xela, \
                ContactileSensor(ct_cfg, finger, normaliser_for(ct_cfg)) as contactile:
            gripper.activate(timeout_s=2.0)
            xela.start()
            contactile.start()
            # a box between the open jaws, level with the fingers, slightly towards the left one
            z = config.gripper.finger_root_z_m + finger.length / 2
            shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=0.05,
                               size_y=BOX_WIDTH_M, size_z=0.05)
            cell.world.objects.append(SimObject("grasped", "clutter", shape, "opaque", np.ones(3), np.eye(4)))
            cell.world.set_pose("grasped", cell.T_world_gripper() @ make_T(np.eye(3), [0.0, OFFSET_M, z - 0.025]))
            status = gripper.move(0.0, 0.2, 60.0, timeout_s=5.0)
            assert status.object_detection == ObjectDetection.CONTACT_CLOSING
            assert status.width_m == pytest.approx(BOX_WIDTH_M - 2 * OFFSET_M, abs=0.0015)
            frame = _until(xela, lambda f: f.normalised.max() >= xela_cfg.tau_f)
            touched = set(np.flatnonzero(frame.normalised >= xela_cfg.tau_f))
            assert touched and touched <= set(xela.layout.pad_taxels("inner"))  # only the gripping face
            assert contactile.latest(max_age_s=0.5).normalised[contactile.layout.pad_taxels("outer")].max() < ct_cfg.tau_f


def test_with_the_worlds_jaws_a_grasp_through_the_real_driver_carries_the_object(cell):
    """The supervisor's simulated cell: the fake Robotiq hands its goals to the world's jaws,
    so the squeezed box is held and follows the arm when the arm moves."""
    with ProtocolCell(cell, time_scale=5.0, world_jaws=True) as fakes:
        config = fakes.config()
        finger = config.gripper.finger
        with RobotiqGripper(config.gripper) as gripper:
            gripper.activate(timeout_s=2.0)
            z = config.gripper.finger_root_z_m + finger.length / 2
            shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=0.05,
                               size_y=BOX_WIDTH_M, size_z=0.05)
            cell.world.objects.append(SimObject("grasped", "clutter", shape, "opaque", np.ones(3), np.eye(4)))
            cell.world.set_pose("grasped", cell.T_world_gripper() @ make_T(np.eye(3), [0.0, 0.0, z - 0.025]))
            status = gripper.move(0.0, 0.2, 60.0, timeout_s=5.0)
            assert status.object_detection == ObjectDetection.CONTACT_CLOSING
            assert status.width_m == pytest.approx(cell.gripper.width_m, abs=0.001)  # the world's jaws decided
            assert cell.gripper.held == "grasped"
            before = cell.world.object("grasped").T_world_object[:3, 3].copy()
            q = cell.ur5.joint_state().q.copy()
            q[0] += 0.1
            cell.ur5.mirror_to(q)  # the arm moves (as the mirror copies it from the driver)
            assert np.linalg.norm(cell.world.object("grasped").T_world_object[:3, 3] - before) > 0.02
            status = gripper.move(config.gripper.stroke_m, 0.2, 60.0, timeout_s=5.0)
            assert cell.gripper.held is None and status.width_m == pytest.approx(config.gripper.stroke_m, abs=1e-3)


def test_the_fake_robotiq_brings_the_world_up_to_date_before_its_jaws_settle_a_goal(cell):
    """``before_jaws`` (the simulated cell's arm mirror) runs before the world's jaws move: a goal
    sent on the arm's arrival closes where the driven arm stands, not where the mirror's last
    periodic copy (10-15 ms earlier, mm higher) left the world's arm."""
    with ProtocolCell(cell, time_scale=5.0, world_jaws=True) as fakes:
        config = fakes.config()
        finger = config.gripper.finger
        z = config.gripper.finger_root_z_m + finger.length / 2
        shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=0.05, size_y=BOX_WIDTH_M,
                           size_z=0.05)
        cell.world.objects.append(SimObject("grasped", "clutter", shape, "opaque", np.ones(3), np.eye(4)))
        between_jaws = cell.T_world_gripper() @ make_T(np.eye(3), [0.0, 0.0, z - 0.025])
        cell.world.set_pose("grasped", between_jaws @ make_T(np.eye(3), [0.3, 0.0, 0.0]))  # not yet there
        fakes.robotiq.before_jaws = lambda: cell.world.set_pose("grasped", between_jaws)  # the catch-up copy
        with RobotiqGripper(config.gripper) as gripper:
            gripper.activate(timeout_s=2.0)
            status = gripper.move(0.0, 0.2, 60.0, timeout_s=5.0)
        assert status.object_detection == ObjectDetection.CONTACT_CLOSING and cell.gripper.held == "grasped"
