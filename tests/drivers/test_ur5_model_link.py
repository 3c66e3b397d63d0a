"""The real ur_rtde client against fake controllers of each series, and the remote-control check."""

import time

import pytest

from core.errors import DeviceError
from drivers.ur5 import UR5RTDEArm
from sim_fakes.ur5.dashboard import answer
from sim_fakes.ur5.state import FakeURController
from tests.ur5_support import fake_controller, ur5_config

CB3 = "127.0.0.112"  # a CB3 UR5, remote control on
LOCAL = "127.0.0.113"  # an e-Series UR5e whose pendant is in Local mode


@pytest.mark.parametrize("model, version, dt", [("ur5", "URSoftware 3.15", 0.008), ("ur5e", "URSoftware 5.11", 0.002)])
def test_the_fake_controller_plays_its_model(model, version, dt):
    c = FakeURController(model=model)
    assert answer(c, "PolyscopeVersion").startswith(version) and c.dt == dt
    assert answer(c, "get robot model") == "UR5"


def test_a_cb3_streams_rtde_at_125_hz(sim_config):
    import rtde_receive
    with fake_controller(CB3, model="ur5"):
        recv = rtde_receive.RTDEReceiveInterface(CB3, -1.0, ["timestamp"])  # -1: the controller's own rate
        try:
            t0 = recv.getTimestamp()
            deadline = time.monotonic() + 2.0
            while recv.getTimestamp() - t0 < 0.2 and time.monotonic() < deadline:
                time.sleep(0.005)  # pace the polling; the condition is the controller clock
            stamps = {round(recv.getTimestamp() - t0, 6)}
            assert recv.getTimestamp() - t0 >= 0.2
            assert all(abs(s / 0.008 - round(s / 0.008)) < 1e-6 for s in stamps)  # 8 ms ticks
        finally:
            recv.disconnect()


def test_the_driver_keeps_the_remote_control_check_on_by_default(sim_config):
    assert sim_config.ur5.remote_control_check  # only fake-facing code turns it off


def test_a_robot_in_local_mode_fails_with_enable_remote_control(sim_config):
    with fake_controller(LOCAL, local_mode=True):
        arm = UR5RTDEArm(ur5_config(sim_config, LOCAL, remote_control_check=True))
        with pytest.raises(DeviceError, match="(?i)remote control"):
            arm.connect()
        assert not arm.connected
        arm_for_fake = UR5RTDEArm(ur5_config(sim_config, LOCAL))  # the check off: connects
        arm_for_fake.connect()
        try:
            assert arm_for_fake.connected
        finally:
            arm_for_fake.close()
