"""The arm's force reading guards what no taxel feels: a bare finger end pressing something.

Without the guard a finger end pressed into a box on the table built the contact force to the
UR's 50 N protective stop (the cell held); with it the touch ends at the guard's rise over the
reading's offset, the arm stays in normal safety mode and the touch reports ``blocked``.
"""

import dataclasses

import numpy as np
import pytest

from config.safety_limits import ur5_safety_limits
from controller.safe_motion import BASELINE_READINGS, ForceGuard
from controller.safety import SafeArm
from controller.touch import guarded_touch
from core.errors import SafetyStop
from drivers.interfaces import SafetyState
from tests.sim_helpers import bare_cell, box_object, gripper_down_at


def test_the_guard_rises_from_the_mean_of_its_first_readings():
    offset = np.array([4.0, -3.0, 2.0])
    noise = np.random.default_rng(0).normal(0.0, 2.0, (BASELINE_READINGS, 3))
    readings = iter([*(offset + noise), offset + [0.0, 0.0, 14.0], offset + [0.0, 0.0, 16.5]])
    guard = ForceGuard(lambda: next(readings), limit_n=15.0)
    trips = [guard() for _ in range(BASELINE_READINGS + 2)]
    assert trips == [False] * (BASELINE_READINGS + 1) + [True]  # the offset is not a rise, 16.5 N is
    assert 15.0 < guard.peak_n < 18.0
    assert ForceGuard(lambda: None, 15.0)() is False  # an arm without a force reading: no guard
    early = iter([offset, offset + [0.0, 0.0, 40.0], offset + [0.0, 0.0, 40.0]])
    guard = ForceGuard(lambda: next(early), limit_n=15.0)
    assert [guard(), guard(), guard()] == [False, True, True]  # a press in the baseline's readings is not averaged in
    assert len(guard.readings) == 1


def _finger_end_on_a_box(sim_config, guard_n):
    """The jaws open 10 cm over a 3 cm box, the right finger's end (no tip pad: bare) over it."""
    box = box_object("box", (0.03, 0.03, 0.08), (0.30, 0.20))  # out of the way until placed
    cell = bare_cell(sim_config, [box])
    with cell:
        limits = dataclasses.replace(ur5_safety_limits(cell.config), force_guard_n=guard_n)
        ur5 = SafeArm(cell.ur5, limits)
        sensors = [s for s in cell.tactile]
        for s in sensors:
            s.start()
        cell.gripper.activate()
        cell.gripper.move(0.10, 0.1, 20.0, timeout_s=5.0)
        g = cell.truth.gripper
        above_tips = g.finger_root_z_m + g.finger.length
        ur5.move_pose(gripper_down_at(cell, [0.10, -0.12, 0.20 + above_tips]))
        T_box = box.T_world_object.copy()
        T_box[:2, 3] = cell.T_world_finger("right")[:2, 3]
        cell.world.set_pose(box.name, T_box)
        ur5.move_pose(gripper_down_at(cell, [0.10, -0.12, 0.09 + above_tips]), linear=True)  # tips 1 cm over the top
        down = np.linalg.inv(cell.truth.T_world_ur5_base)[:3, :3] @ [0.0, 0.0, -1.0]
        start = ur5.model.fk(ur5.joint_state().q)
        try:
            return guarded_touch(ur5, sensors, start, down, max_travel_m=0.03, speed_m_s=0.03, tau_f=1.1,
                                 max_force_n=15.0, max_sample_age_s=0.5), cell
        finally:
            cell.last_force_n = cell.ur5.last_contact.max_force_n
            cell.last_safety = cell.ur5.safety_state()


def test_a_bare_finger_end_on_a_box_stops_at_the_force_guard_not_the_protective_stop(sim_config):
    result, cell = _finger_end_on_a_box(sim_config, guard_n=15.0)
    assert result.blocked and not result.contacted  # no taxel faces the box: the tips are bare
    assert cell.last_safety is SafetyState.NORMAL
    assert 15.0 - 2 * 5.0 < cell.last_force_n < 50.0  # the guard's rise (the reading's error on it), not 50 N
    assert 0.005 < result.travel_m < 0.015  # it met the top 1 cm down


def test_without_the_guard_the_same_press_protective_stops(sim_config):
    with pytest.raises(SafetyStop, match="protective stop"):
        _finger_end_on_a_box(sim_config, guard_n=None)
