"""The guarded move with real ur_rtde, stopped by simulated fingers touching the simulated
table; and a protective stop in the middle of one, with recovery."""

import time

import numpy as np
import pytest

from core.errors import SafetyStop
from drivers.interfaces import SafetyState
from sim_fakes.ur5 import TactileContact, mirror_joints
from sim_fakes.world import SimCell
from tests.ur5_support import connected_arm, fake_controller, ur5_config

HOST = "127.0.0.3"
START_GAP_M = 0.004  # the XELA fingertip starts this far above the table
DOWN = [0.0, 0.0, -1.0]  # base z is world z (the base is only turned about z)


@pytest.fixture(scope="module")
def cell(sim_config):
    cell = SimCell(sim_config)
    for device in cell.devices:
        device.connect()
    xela = next(s for s in cell.tactile if s.name == "xela")
    xela.start()
    xela.bias(samples=10)
    return cell


@pytest.fixture(scope="module")
def fake():
    with fake_controller(HOST, pstop_unlock_delay_s=0.2) as f:
        yield f


@pytest.fixture(scope="module")
def arm(fake, sim_config):
    arm = connected_arm(ur5_config(sim_config, HOST))
    yield arm
    arm.close()


def tip_gap_m(cell, q) -> float:
    """Signed distance (m) from the XELA fingertip taxels to the nearest object at joints ``q``."""
    mirror_joints(cell.ur5, q)
    xela = next(s for s in cell.tactile if s.name == "xela")
    return float(cell.world.signed_distance(xela.world_taxels()[0])[0].min())


@pytest.fixture
def above_table(arm, cell):
    """Put the fingertip START_GAP_M above the table (by the cell's geometry) and return q."""
    q = arm.joint_state().q
    T = arm.model.fk(q)
    T[2, 3] -= tip_gap_m(cell, q) - START_GAP_M
    arm.move_pose(T, speed_scale=1.0, timeout_s=10.0)
    q = arm.joint_state().q
    assert tip_gap_m(cell, q) == pytest.approx(START_GAP_M, abs=3e-4)
    return q


def test_guarded_move_stops_on_simulated_contact(arm, fake, cell, above_table):
    contact = TactileContact(cell, ["xela"])
    result = arm.guarded_move(DOWN, contact, speed_m_s=0.02, max_travel_m=0.02)
    assert result.contacted and result.reason == "contact"
    assert result.stop_cycles is not None and result.stop_cycles <= 1
    # the pose at contact is the pose of the sample that fired: fingertip just inside the table
    assert -5e-4 < tip_gap_m(cell, result.q_at_contact) <= 0.0
    assert np.allclose(result.T_base_tool_at_contact, arm.model.fk(result.q_at_contact))
    assert result.travel_m == pytest.approx(START_GAP_M, abs=1.5e-3)  # commanded lead: servoj lag
    # the controller's target stopped there: after settling the arm is still within 1 mm of it
    state = fake.state()
    assert state["motion"] == "idle"
    assert tip_gap_m(cell, np.array(state["q"])) > -1e-3


def test_guarded_move_without_contact_ends_at_max_travel(arm, cell, above_table):
    contact = TactileContact(cell, ["xela"])
    result = arm.guarded_move([0.0, 0.0, 1.0], contact, speed_m_s=0.05, max_travel_m=0.005)
    assert not result.contacted and result.reason == "max_travel"
    assert result.travel_m == pytest.approx(0.005, abs=1e-6)
    assert tip_gap_m(cell, arm.joint_state().q) == pytest.approx(START_GAP_M + 0.005, abs=5e-4)


def test_guarded_speed_over_the_cell_limit_is_refused(arm):
    with pytest.raises(SafetyStop, match="max_tcp_speed_m_s"):
        arm.guarded_move(DOWN, lambda s: False, speed_m_s=1.0, max_travel_m=0.01)


def test_protective_stop_during_guarded_move_then_recovery(arm, fake, cell, above_table):
    injected = []

    def predicate(state):
        if len(injected) == 0 and state.controller_time_s > 0:
            fake.command("pstop")  # mid-approach, well before the table
            injected.append(time.monotonic())
        return False

    with pytest.raises(SafetyStop, match="PROTECTIVE_STOP"):
        arm.guarded_move(DOWN, predicate, speed_m_s=0.01, max_travel_m=0.003)
    assert time.monotonic() - injected[0] < 0.3  # typically a few ms: the next state shows it
    assert arm.safety_state() is SafetyState.PROTECTIVE_STOP
    assert fake.state()["motion"] == "idle"
    with pytest.raises(SafetyStop, match="operator"):
        arm.recover()
    arm.recover(operator_ack=True)  # unlock (retried past the controller's refusal delay) + re-upload
    assert arm.safety_state() is SafetyState.NORMAL
    arm.move_joints(above_table, speed_scale=1.0, timeout_s=5.0)


def test_a_move_that_ran_its_whole_travel_has_no_stop_cycles():
    """It stopped at max travel, not on a contact (this raised TypeError and ended `cell bench loop`)."""
    from drivers.ur5.guarded import GuardedMoveResult

    result = GuardedMoveResult(contacted=False, reason="max_travel", travel_m=0.014, cycles=400, stop_cycle=380)
    assert result.stop_cycles is None
    assert GuardedMoveResult(True, "contact", 0.01, 300, contact_cycle=250, stop_cycle=251).stop_cycles == 1
