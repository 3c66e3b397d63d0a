"""The fake UR controller meets the simulated world: a move into the table protective-stops,
visible over RTDE with the contact force, as on the real controller's force limit."""

import numpy as np
import pytest

from core.errors import CellError
from core.transforms import T_to_rotvec
from drivers.interfaces import SafetyState
from sim_fakes.ur5.state import NORMAL, PROTECTIVE_STOP, FakeURController
from sim_fakes.ur5.world_mirror import world_contact
from tests.sim_helpers import bare_cell, box_object, gripper_down_at
from tests.ur5_support import connected_arm, fake_controller, ur5_config

HOST = "127.0.0.61"


def _tip_pose(cell, tip_z):
    g = cell.truth.gripper
    return gripper_down_at(cell, [0.0, -0.25, tip_z + g.finger_root_z_m + g.finger.length])


def test_a_movel_into_the_table_protective_stops_with_its_force(sim_config):
    with bare_cell(sim_config, [box_object("box", (0.05, 0.05, 0.05), (0.2, 0.1))]) as cell:
        q0 = cell.ur5.model.ik(_tip_pose(cell, 0.02), q_seed=cell.ur5.joint_state().q).q
        ctrl = FakeURController(q0, contact=world_contact(cell), protective_stop_force_n=50.0, contact_every=1)
        ctrl.motion.movel(T_to_rotvec(_tip_pose(cell, -0.05)), 0.1, 1.0)
        for _ in range(2000):
            ctrl.tick(0)
            if ctrl.safety_mode != NORMAL:
                break
        assert ctrl.output("safety_mode") == PROTECTIVE_STOP
        force = ctrl.output("actual_TCP_force")
        assert force[2] > 50.0 and any("contact force" in e for e in ctrl.events)
        q_stop = ctrl.motion.q.copy()
        for _ in range(50):
            ctrl.tick(0)
        np.testing.assert_array_equal(ctrl.motion.q, q_stop)  # it stays stopped


def test_light_contact_reports_a_tcp_force_without_stopping(sim_config):
    with bare_cell(sim_config, [box_object("box", (0.05, 0.05, 0.05), (0.2, 0.1))]) as cell:
        q_low = cell.ur5.model.ik(_tip_pose(cell, -0.0002), q_seed=cell.ur5.joint_state().q).q
        ctrl = FakeURController(q_low, contact=world_contact(cell), contact_every=1)
        ctrl.tick(0)
        force = np.array(ctrl.output("actual_TCP_force")[:3])
        assert ctrl.safety_mode == NORMAL and 0.5 < np.linalg.norm(force) < 50.0


def test_over_rtde_the_driver_sees_the_protective_stop(sim_config):
    from sim_fakes.world import SimCell

    cell = SimCell(sim_config, seed=4)  # the process builds the same cell from this seed
    with cell:
        T_home = cell.ur5.tool_pose().T_base_tool
    with fake_controller(HOST, world_seed=4) as fake:
        arm = connected_arm(ur5_config(sim_config, HOST))
        try:
            T_low = T_home.copy()
            T_low[2, 3] -= T_home[2, 3] + 0.05  # 5 cm below the table top, straight down
            with pytest.raises(CellError):
                arm.move_pose(T_low, linear=True, speed_scale=0.3)
            assert arm.safety_state() == SafetyState.PROTECTIVE_STOP
            assert fake.state()["safety_mode"] == PROTECTIVE_STOP
        finally:
            arm.close()


def test_an_external_contact_force_protective_stops_and_a_lighter_one_lets_the_arm_back_away():
    """The supervisor's simulated cell judges contact in its own world and sends the force here."""
    ctrl = FakeURController(external_contact=True, protective_stop_force_n=50.0)
    ctrl.external_force[:] = [0.0, 0.0, 20.0]
    ctrl.tick(0)
    assert ctrl.safety_mode == NORMAL and ctrl.output("actual_TCP_force")[2] == 20.0
    ctrl.external_force[:] = [0.0, 0.0, 80.0]
    ctrl.tick(0)
    assert ctrl.safety_mode == PROTECTIVE_STOP
    ctrl.pstop_unlock_delay_s = 0.0
    ctrl.unlock_protective_stop()
    ctrl.tick(0)  # the same report again: the arm, unlocked, may back away from that contact
    assert ctrl.safety_mode == NORMAL
    ctrl.external_force[:] = [0.0, 0.0, 90.0]  # pressed harder: stopped again
    ctrl.tick(0)
    assert ctrl.safety_mode == PROTECTIVE_STOP


def test_the_force_link_reaches_the_fake_controller_process():
    with fake_controller(HOST, external_contact=True, pstop_force_n=30.0) as fake:
        link = fake.force_link()
        try:
            link([0.0, 0.0, 10.0])
            assert fake.state()["safety_mode"] == NORMAL
            link([0.0, 0.0, 45.0])
            state = fake.wait_for(lambda s: s["safety_mode"] == PROTECTIVE_STOP, 2.0, "protective stop")
            assert any("45.0 N above the 30 N" in e for e in state["events"])
        finally:
            link.close()
