"""The bridge's libfranka backend running its 1 kHz loop against the pylibfranka stand-in:
motion, reflexes and recovery, the Franka Hand's timeouts, an unreachable robot."""

import time

import numpy as np
import pytest

from core.errors import DeviceError, DeviceTimeout
from drivers.panda import LibfrankaBackend
from planning.kinematics import load_panda
from planning.trajectories import MotionLimits
from sim_fakes.panda import pylibfranka_standin as standin


@pytest.fixture()
def backend(sim_config):
    lim = sim_config.panda.joint_limits
    names = load_panda().joint_names
    limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max, names)
    b = LibfrankaBackend("172.16.0.2", limits, servo_timeout_s=0.2, realtime=False, module=standin)
    b.start()
    yield b
    b.close()


def _wait(predicate, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.005)  # pace the polling; the condition is the backend's state


def test_the_loop_reads_the_robot_and_publishes_its_state(backend):
    _wait(lambda: backend.state().q is not None)
    s = backend.state()
    assert np.allclose(s.q, standin.Q_START) and s.mode_name == "idle" and backend.motion_blocker() is None


def test_a_move_runs_a_1khz_control_session_to_the_target(backend):
    target = standin.Q_START + np.array([0.2, -0.1, 0.1, 0.1, 0, 0.1, 0])
    ticket = backend.motion.start_move(target, 0.5, 10.0)
    assert ticket.wait(10.0) and ticket.outcome == "done"
    _wait(lambda: np.allclose(backend.state().q, target, atol=1e-6))
    periods = np.array([p for p, _ in backend.robot.cycles[1:]])
    assert len(periods) > 100 and np.median(periods) == pytest.approx(0.001, abs=2e-4)


def test_a_reflex_halts_the_motion_until_recover(backend):
    ticket = backend.motion.start_move(standin.Q_START + 0.3, 0.2, 20.0)
    _wait(lambda: backend.motion.phase == "moving")
    backend.robot.inject_reflex("cartesian_reflex")
    assert ticket.wait(5.0) and ticket.outcome == "fault" and "cartesian_reflex" in ticket.message
    _wait(lambda: backend.motion_blocker() is not None)
    assert "recover" in backend.motion_blocker()
    backend.recover(2.0)
    assert backend.motion_blocker() is None and backend.state().errors == 0
    assert backend.motion.start_move(backend.state().q + 0.05, 0.5, 10.0).wait(10.0)


def test_a_setpoint_too_fast_for_the_robot_is_its_reflex(backend):
    backend.motion.servo(backend.state().q)  # servo mode, then an impossible jump through the generator's back
    _wait(lambda: backend.motion.phase == "servo")
    backend.robot._ctrl.q = backend.robot._ctrl.q + 0.5  # the robot is elsewhere: the next setpoint jumps
    _wait(lambda: backend.motion.phase == "halted")
    assert "velocity_limits_violation" in backend.motion_blocker() or "recover" in backend.motion_blocker()


def test_the_hand_moves_and_a_slow_move_times_out_and_stops(backend):
    assert backend.gripper({"action": "move", "width_m": 0.06, "speed_m_s": 0.1, "timeout_s": 2.0})["width_m"] \
        == pytest.approx(0.06)
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="told to stop"):
        backend.gripper({"action": "move", "width_m": 0.0, "speed_m_s": 0.005, "timeout_s": 0.2})
    assert time.monotonic() - t0 < 1.0
    _wait(lambda: backend.hand._stopped.is_set())
    assert 0.0 < backend.hand.width < 0.06  # stopped on the way


def test_an_unreachable_robot_is_a_clear_error(sim_config):
    lim = sim_config.panda.joint_limits
    limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max, load_panda().joint_names)
    b = LibfrankaBackend("0.0.0.0", limits, servo_timeout_s=0.2, module=standin)
    with pytest.raises(DeviceError, match="cannot reach the Panda at 0.0.0.0.*FCI"):
        b.start()
