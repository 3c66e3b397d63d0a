"""The Robotiq driver (pymodbus RTU) against the fake gripper: activation, moves, grasps, faults."""

import numpy as np
import pytest

from core.errors import DeviceError, DeviceTimeout, SafetyStop
from core.transforms import make_T
from drivers.gripper import RobotiqGripper
from drivers.interfaces import ObjectDetection
from sim_fakes.gripper import FakeRobotiq, world_touch_probe


@pytest.fixture()
def make(sim_config):
    """make(**fake_kwargs) -> (gripper, fake), connected; both closed after the test."""
    opened = []

    def _make(**kwargs):
        fake = FakeRobotiq(sim_config.gripper, time_scale=50.0, **kwargs).start()
        cfg = sim_config.gripper.model_copy(update={"port": fake.port, "activation_timeout_s": 1.0,
                                                    "poll_period_s": 0.002})
        gripper = RobotiqGripper(cfg)
        gripper.connect()
        opened.append((gripper, fake))
        return gripper, fake

    yield _make
    for gripper, fake in opened:
        gripper.close()
        fake.stop()


def test_activation_then_open_and_close(make, sim_config):
    gripper, fake = make()
    assert not gripper.status().activated
    s = gripper.activate()
    assert s.activated and s.width_m == pytest.approx(sim_config.gripper.stroke_m)
    s = gripper.move(0.05, 0.2, 50.0)
    assert s.object_detection == ObjectDetection.AT_POSITION and s.width_m == pytest.approx(0.05, abs=0.001)
    s = gripper.move(0.12, 0.25, 50.0)
    assert s.width_m == pytest.approx(0.12, abs=0.001) and not s.object_detected
    assert gripper.health().ok and gripper.health().state == "activated"


def test_closing_on_an_object_reports_a_grasp(make):
    gripper, fake = make(touching=lambda width: width <= 0.062)
    gripper.activate()
    s = gripper.move(0.0, 0.25, 80.0)
    assert s.object_detection == ObjectDetection.CONTACT_CLOSING and s.object_detected
    assert s.width_m == pytest.approx(0.062, abs=0.14 / 255 + 0.0005) and s.current_a > 0


def test_grasp_detection_from_the_simulated_world(make, sim_config):
    from tests.sim_helpers import box_object, world_with

    # a 40 mm wide box between the jaws: gripper at 0.3 m, fingers pointing down (-z)
    world = world_with(box_object("block", (0.05, 0.04, 0.20), (0.0, 0.0)))
    T_world_gripper = make_T(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 0.30])
    touching = world_touch_probe(world, lambda: T_world_gripper, sim_config.gripper)
    gripper, _ = make(touching=touching)
    gripper.activate()
    s = gripper.move(0.0, 0.25, 80.0)
    assert s.object_detection == ObjectDetection.CONTACT_CLOSING
    assert s.width_m == pytest.approx(0.04, abs=0.002)


def test_a_gripper_that_never_finishes_activating_times_out_clearly(make):
    gripper, _ = make(never_activates=True)
    with pytest.raises(DeviceTimeout, match="activation not finished.*gSTA=1"):
        gripper.activate(timeout_s=0.2)
    with pytest.raises(DeviceError, match="not activated"):
        gripper.move(0.05, 0.1, 20.0)


def test_a_major_fault_needs_reset_and_reactivation(make):
    gripper, fake = make()
    gripper.activate()
    fake.set_fault(0x0E)
    with pytest.raises(DeviceError, match="major fault 0x0E.*overcurrent.*activate"):
        gripper.move(0.05, 0.1, 20.0)
    assert not gripper.health().ok and gripper.health().state == "fault"
    assert gripper.activate().fault_code == 0
    assert gripper.move(0.05, 0.1, 20.0).width_m == pytest.approx(0.05, abs=0.001)


def test_commands_outside_the_limits_are_refused(make, sim_config):
    gripper, _ = make()
    gripper.activate()
    for args in ((0.2, 0.1, 10.0), (0.05, 1.0, 10.0), (0.05, 0.1, 500.0)):
        with pytest.raises(SafetyStop, match="outside"):
            gripper.move(*args)


def test_corrupt_replies_are_retried_then_reported(make):
    gripper, fake = make()
    fake.corrupt_replies = 1
    assert not gripper.status().activated  # one bad CRC: pymodbus drops it, the retry succeeds
    fake.corrupt_replies = 10
    with pytest.raises(DeviceTimeout, match="no answer"):
        gripper.status()


def test_unplugged_adapter_is_a_device_error_then_reconnects(make):
    gripper, fake = make()
    gripper.activate()
    fake.unplug()
    with pytest.raises(DeviceError):
        gripper.status()
    fake.plug()
    gripper.reconnect()
    assert gripper.status().activated  # the gripper kept its state; only the cable came and went
