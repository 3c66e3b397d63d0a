"""Fake arms and gripper: limits refused, motion in simulated time, grasp detection."""

import numpy as np
import pytest

from config.hand_geometry import T_gripper_finger
from core.errors import DeviceError, SafetyStop
from drivers.interfaces import ObjectDetection, SafetyState
from planning.kinematics import load_panda, load_ur5
from sim_fakes.world import PANDA_HOME, UR5_HOME, SimArm, SimClock, SimGripper
from tests.sim_helpers import box_object, world_with


@pytest.fixture()
def ur5(sim_config):
    arm = SimArm("ur5", load_ur5(), sim_config.ur5.joint_limits, SimClock(), UR5_HOME)
    arm.connect()
    return arm


def test_move_takes_simulated_time_within_limits(ur5, sim_config):
    target = UR5_HOME + np.array([0.5, -0.3, 0.2, 0.1, 0.0, 0.4])
    t0 = ur5.clock.now_ns()
    state = ur5.move_joints(target, speed_scale=1.0)
    elapsed = (state.t_ns - t0) / 1e9
    np.testing.assert_allclose(state.q, target)
    # No joint can have moved faster than its velocity limit on average.
    assert np.all(np.abs(target - UR5_HOME) / elapsed <= np.asarray(sim_config.ur5.joint_limits.dq_max))
    np.testing.assert_allclose(ur5.tool_pose().T_base_tool, ur5.model.fk(target))


def test_command_beyond_joint_limits_is_refused(ur5):
    before = ur5.joint_state().q
    bad = before.copy()
    bad[2] = 3.5  # elbow limited to +-pi in the config
    with pytest.raises(SafetyStop, match=r"q\[2\].*outside the joint limits"):
        ur5.move_joints(bad)
    np.testing.assert_array_equal(ur5.joint_state().q, before)


def test_panda_limits_come_from_config(sim_config):
    panda = SimArm("panda", load_panda(), sim_config.panda.joint_limits, SimClock(), PANDA_HOME)
    panda.connect()
    bad = PANDA_HOME.copy()
    bad[3] = 0.0  # joint 4 must stay below -0.0698 rad
    with pytest.raises(SafetyStop, match="panda"):
        panda.move_joints(bad)


def test_servo_step_beyond_velocity_limit_is_refused(ur5):
    q = ur5.joint_state().q
    ur5.servo_joints(q + 0.005)  # 2.5 rad/s at 500 Hz: allowed
    with pytest.raises(SafetyStop, match="velocity limit"):
        ur5.servo_joints(q + 0.05)  # 25 rad/s


def test_nan_command_is_refused(ur5):
    with pytest.raises(SafetyStop, match="finite"):
        ur5.move_joints([np.nan] * 6)


def test_protective_stop_holds_the_arm(ur5):
    ur5.trigger_protective_stop()
    assert ur5.safety_state() is SafetyState.PROTECTIVE_STOP and not ur5.health().ok
    with pytest.raises(SafetyStop, match="protective_stop"):
        ur5.move_joints(UR5_HOME)
    ur5.recover()
    ur5.move_joints(UR5_HOME)


def test_unreachable_pose_is_refused(ur5):
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    with pytest.raises(SafetyStop, match="out of reach"):
        ur5.move_pose(far)


def _gripper(sim_config, world):
    # Gripper hanging down over the world origin, fingertips 1 cm above the table.
    g = sim_config.gripper
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = g.finger_root_z_m + g.finger.length + 0.01
    gripper = SimGripper(g, world, lambda: T, SimClock())
    gripper.connect()
    return gripper


def test_gripper_closes_on_object_and_reports_it(sim_config):
    gripper = _gripper(sim_config, world_with(box_object("block", (0.04, 0.05, 0.08), (0.0, 0.0))))
    with pytest.raises(DeviceError, match="not activated"):
        gripper.move(0.0, 0.1, 20.0)
    gripper.activate()
    status = gripper.move(0.0, 0.1, 20.0)
    assert status.object_detection is ObjectDetection.CONTACT_CLOSING and status.object_detected
    assert status.width_m == pytest.approx(0.05, abs=0.001)  # the block is 5 cm across the jaws (gripper y)


def test_gripper_without_object_reaches_position(sim_config):
    gripper = _gripper(sim_config, world_with())
    gripper.activate()
    t0 = gripper.clock.now_ns()
    status = gripper.move(0.02, 0.1, 20.0)
    assert status.object_detection is ObjectDetection.AT_POSITION and not status.object_detected
    assert status.width_m == pytest.approx(0.02)
    assert (status.t_ns - t0) / 1e9 == pytest.approx((0.14 - 0.02) / 0.1, rel=0.01)
    with pytest.raises(SafetyStop, match="width_m"):
        gripper.move(0.5, 0.1, 20.0)


def test_finger_frames_face_each_other(sim_config):
    left = T_gripper_finger(sim_config.gripper, "left", 0.08)
    right = T_gripper_finger(sim_config.gripper, "right", 0.08)
    assert left[1, 3] - right[1, 3] == pytest.approx(0.08)
    np.testing.assert_allclose(left[:3, 1], [0, -1, 0])  # inner face of the left finger points at the right one
    np.testing.assert_allclose(right[:3, 1], [0, 1, 0])
