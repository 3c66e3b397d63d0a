"""The envelope on the real UR5 path: real ur_rtde against the fake controller, the arm from
the cell assembly. The two measured cases of issue #10 (a joint target 19 cm under the table
top, a 0.5 m guarded move) are refused with the arm above the table, and a servo stream that
drifts out of the box is stopped at its first bad setpoint."""

import numpy as np
import pytest

from controller import assembly
from core.errors import LimitViolation
from drivers.ur5 import plan_line
from tests.ur5_support import TEST_UR5, fake_controller

HOST = "127.0.0.41"
DOWN = [0.0, 0.0, -1.0]
SERVOJ, MOVEJ, SERVO_STOP = "11", "1", "16"


@pytest.fixture(scope="module")
def fake():
    with fake_controller(HOST) as f:
        yield f


@pytest.fixture(scope="module")
def arm(fake, sim_config):
    arm = assembly.ur5(sim_config, host=HOST, **TEST_UR5)
    arm.connect()
    yield arm
    arm.close()


def _lowest_tool_z(arm, q) -> float:
    return float(arm.envelope.world_points(q)[:, 2].min())


def _tool0_at_world_z(arm, z: float) -> np.ndarray:
    """Joints putting tool0 at world height ``z``, same orientation and xy as now (IK)."""
    q = arm.joint_state().q
    T = arm.model.fk(q)
    T[2, 3] = z - arm.limits.T_world_base[2, 3]
    solution = arm.model.ik(T, q_seed=q)
    assert solution.success
    return solution.q


def _inside(arm, q) -> bool:
    try:
        arm.envelope.check_configuration(q, "probe")
        return True
    except LimitViolation:
        return False


def _lower_to_clearance(arm, clearance_m: float) -> None:
    """Move straight down until the lowest tool point is ``clearance_m`` above the box floor."""
    q = arm.joint_state().q
    T = arm.model.fk(q)
    T[2, 3] -= _lowest_tool_z(arm, q) - (arm.limits.workspace.min[2] + clearance_m)
    arm.move_pose(T, speed_scale=1.0, timeout_s=10.0)


def test_a_joint_target_under_the_table_is_refused_before_it_is_sent(arm, fake):
    q_bad = _tool0_at_world_z(arm, -0.191)  # the measured case: tool0 19 cm under the table top
    arm.arm.model.check_joint_limits(q_bad)  # within the joint limits: the raw driver's only check
    before = fake.state()
    with pytest.raises(LimitViolation) as info:
        arm.move_joints(q_bad)
    assert info.value.quantity.endswith(".z_m") and info.value.value < arm.limits.workspace.min[2], info.value
    assert "outside the workspace" in str(info.value)
    after = fake.state()
    assert after["commands"].get(MOVEJ, 0) == before["commands"].get(MOVEJ, 0)
    assert _lowest_tool_z(arm, np.array(after["q"])) > 0.0  # still above the table


def test_guarded_moves_into_the_table_are_refused_above_it(arm, fake):
    never = lambda state: False  # noqa: E731  no contact: only the envelope can stop it
    before = fake.state()
    with pytest.raises(LimitViolation) as info:  # the measured case: 0.5 m straight down
        arm.guarded_move(DOWN, never, speed_m_s=0.05, max_travel_m=0.5)
    assert info.value.quantity == "guarded_travel_m" and info.value.limit == arm.limits.max_guarded_travel_m
    # Within the travel limit, but the line goes through the table top: refused at its first bad waypoint.
    _lower_to_clearance(arm, 0.10)
    before = fake.state()
    with pytest.raises(LimitViolation) as info:
        arm.guarded_move(DOWN, never, speed_m_s=0.05, max_travel_m=arm.limits.max_guarded_travel_m)
    # the fingers' body box reaches the floor slab (top at the box floor) with the fingertip point
    assert info.value.quantity.startswith("fingertip") or info.value.quantity == "collision", info.value
    assert "table" in str(info.value) or info.value.limit == arm.limits.workspace.min[2], info.value
    after = fake.state()
    assert after["commands"].get(SERVOJ, 0) == before["commands"].get(SERVOJ, 0)  # nothing was streamed
    assert np.allclose(after["q"], before["q"], atol=1e-6)


def test_a_servo_stream_drifting_out_of_the_box_stops_at_the_first_bad_setpoint(arm, fake):
    # Start with the lowest tool point 4 mm over the box floor, then stream 0.2 mm per cycle down.
    _lower_to_clearance(arm, 0.004)
    q0 = arm.joint_state().q
    line = plan_line(arm.model, q0, DOWN, 0.010, path_step_m=0.0002)
    first_bad = next(k for k, qk in enumerate(line) if not _inside(arm, qk))
    assert first_bad > 5 and _lowest_tool_z(arm, line[first_bad]) < arm.limits.workspace.min[2] + 1e-3
    stream = arm.servo_stream()
    stops_before = fake.state()["commands"].get(SERVO_STOP, 0)
    ctrl, sent = stream.link.ctrl, 0
    with pytest.raises(LimitViolation) as info:
        for qk in line[1:]:
            t0 = ctrl.initPeriod()
            stream.read()
            stream.send(qk)
            sent += 1
            ctrl.waitPeriod(t0)
    assert sent == first_bad - 1, (sent, first_bad)  # every setpoint before the bad one went out, not it
    assert info.value.quantity.startswith("fingertip") or info.value.quantity == "collision", info.value
    assert not stream.active and np.allclose(stream.q_cmd, line[first_bad - 1])
    state = fake.wait_for(lambda s: s["motion"] == "idle", 2.0, "the stream stopped by servoStop")
    assert state["commands"].get(SERVO_STOP, 0) == stops_before + 1
    assert _lowest_tool_z(arm, np.array(state["q"])) >= arm.limits.workspace.min[2] - 1e-4
    assert stream.check_cost.checks == first_bad  # its cost is a benchmark figure (cell bench loop), not a test
