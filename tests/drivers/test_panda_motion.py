"""The bridge's motion generator, ticked by hand with a fake clock (no threads, no Zenoh)."""

import numpy as np
import pytest

from core.errors import DeviceTimeout, SafetyStop
from drivers.panda import Busy, JointMotionGenerator
from planning.trajectories import MotionLimits
from sim_fakes.world import PANDA_HOME

DT = 0.002


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def gen(sim_config):
    lim = sim_config.panda.joint_limits
    limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max)
    clock = FakeClock()
    g = JointMotionGenerator(limits, PANDA_HOME, dt=DT, servo_timeout_s=0.1, clock=clock)
    g.clock = clock
    return g


def run(gen, seconds: float):
    for _ in range(int(round(seconds / DT))):
        gen.clock.t += DT
        q, dq = gen.tick(DT)
    return q, dq


def test_a_move_lands_on_its_target_at_rest(gen):
    target = PANDA_HOME + np.array([0.3, 0, 0, 0, 0, 0, 0])
    ticket = gen.start_move(target, 0.5, timeout_s=10.0)
    assert gen.phase == "moving" and ticket.duration_s > 0
    with pytest.raises(Busy):
        gen.start_move(PANDA_HOME, 0.5, 10.0)
    q, dq = run(gen, ticket.duration_s + 0.01)
    assert ticket.outcome == "done" and gen.phase == "idle"
    np.testing.assert_allclose(q, target, atol=1e-9)
    assert not dq.any()


def test_a_move_longer_than_its_timeout_is_refused_before_it_starts(gen):
    with pytest.raises(DeviceTimeout, match="over timeout_s"):
        gen.start_move(PANDA_HOME + 1.0 * np.eye(7)[0], 0.05, timeout_s=0.1)
    assert gen.phase == "idle"


def test_a_target_outside_the_joint_limits_is_refused(gen):
    bad = PANDA_HOME.copy()
    bad[3] = 0.0  # joint 4 must stay below -0.0698 rad
    with pytest.raises(SafetyStop, match="panda|joint"):
        gen.start_move(bad, 0.5, 10.0)


def test_stop_brakes_to_rest_short_of_the_target_and_ends_the_move_as_stopped(gen):
    target = PANDA_HOME + np.array([1.5, 0, 0, 0, 0, 0, 0])
    move = gen.start_move(target, 0.5, 10.0)
    run(gen, move.duration_s / 3)
    stop = gen.stop()
    q, dq = run(gen, 0.5)
    assert stop.outcome == "done" and move.outcome == "stopped" and gen.phase == "idle"
    assert not dq.any() and abs(q[0] - target[0]) > 0.1


def test_a_servo_stream_that_pauses_is_braked_to_rest(gen):
    for k in range(1, 21):
        gen.servo(PANDA_HOME + np.array([0.002 * k, 0, 0, 0, 0, 0, 0]))
        run(gen, DT)
    assert gen.phase == "servo"
    run(gen, 0.3)  # no setpoints for longer than servo_timeout_s
    assert gen.phase == "idle"
    assert gen.setpoint()[0][0] == pytest.approx(PANDA_HOME[0] + 0.04, abs=0.01)


def test_a_fault_ends_the_motion_as_fault_and_holds_until_released(gen):
    move = gen.start_move(PANDA_HOME + 0.5 * np.eye(7)[0], 0.5, 10.0)
    run(gen, 0.1)
    gen.halt("reflex: collision")
    assert move.outcome == "fault" and "collision" in move.message and gen.phase == "halted"
    with pytest.raises(Busy):
        gen.start_move(PANDA_HOME, 0.5, 10.0)
    gen.release(PANDA_HOME)
    assert gen.phase == "idle"


def test_a_move_running_past_its_deadline_is_stopped_as_timeout(gen):
    move = gen.start_move(PANDA_HOME + 1.0 * np.eye(7)[0], 0.2, timeout_s=10.0)
    gen.clock.t += 11.0  # the loop stalled past the deadline
    run(gen, 0.6)
    assert move.outcome == "timeout" and gen.phase == "idle"
