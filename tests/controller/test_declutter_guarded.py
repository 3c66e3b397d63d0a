"""Declutter descents and sweeps run guarded on the arm's force reading.

A push planned from a view, then a block the view never showed put under the push's descent:
the closed fingers come down on its top, which gives nowhere. Unguarded, the linear descent
pressed it to the UR5's 50 N protective stop (SafetyStop: the cell held); guarded, the descent
ends at the force guard, the arm withdraws straight up in normal safety mode and the record
says why, for the next top view to decide.
"""

import dataclasses

import numpy as np
import pytest

from config.safety_limits import ur5_safety_limits
from controller.phases.declutter.execute import execute
from controller.safety import SafeArm
from core.errors import SafetyStop
from drivers.interfaces import SafetyState
from tests.controller.test_declutter_run import plan_first
from tests.declutter_scenes import cell_with, sim_config, target_box
from tests.sim_helpers import box_object


def _push_onto_an_unseen_block(guard_n):
    config = sim_config()
    cell = cell_with(config, target_box(), box_object("a", (0.04, 0.05, 0.06), (0.065, 0.0)))
    with cell:
        devices, plan = plan_first(cell, config, "push")
        devices.ur5 = SafeArm(cell.ur5, dataclasses.replace(ur5_safety_limits(config), force_guard_n=guard_n))
        start = next(s for s in plan.steps if s.label == "descend").T_world_gripper
        block = box_object("unseen", (0.02, 0.02, 0.03), start[:2, 3])  # under the closed fingertips
        cell.world.objects.append(block)
        cell.world.set_pose(block.name, block.T_world_object)
        try:
            return execute(plan, devices, 1), cell
        finally:
            cell.final_safety = cell.ur5.safety_state()
            cell.final_force_n = cell.ur5.last_contact.max_force_n


def test_a_push_whose_descent_meets_an_unseen_block_is_withdrawn_not_held():
    record, cell = _push_onto_an_unseen_block(15.0)
    assert record.blocked and record.steps_done == ["close", "above start", "withdraw"], record.steps_done
    assert "force guard" in record.note and record.to_json()["blocked"] is True
    assert cell.final_safety is SafetyState.NORMAL and cell.final_force_n < 1.0  # withdrawn clear of it


def test_unguarded_the_same_descent_protective_stops():
    with pytest.raises(SafetyStop, match="protective stop"):
        _push_onto_an_unseen_block(None)


def test_a_step_longer_than_one_guarded_move_runs_guarded_all_the_way():
    # The first version moved unguarded to the last 150 mm: a 183 mm sweep met a lid in its first
    # 33 mm and protective-stopped (bench seed 0). A stand-in arm records what was commanded.
    from types import SimpleNamespace

    from controller.safe_motion import guarded_line
    from core.transforms import make_T

    down = np.diag([1.0, -1.0, -1.0])
    calls = []
    arm = SimpleNamespace(
        limits=SimpleNamespace(force_guard_n=15.0, max_guarded_travel_m=0.15, max_tcp_speed_m_s=0.25),
        model=SimpleNamespace(fk=lambda q: make_T(down, [0.0, 0.06, 0.4])),
        arm=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(6)), external_force=lambda: np.zeros(3)),
        move_pose=lambda *a, **k: calls.append(("move_pose", None)),
        guarded_move=lambda d, p, **k: calls.append(("guarded", k["max_travel_m"]))
        or SimpleNamespace(reason="max_travel", travel_m=k["max_travel_m"]))
    assert guarded_line(arm, make_T(down, [0.0, -0.123, 0.4]), speed_m_s=0.05) is None
    assert [kind for kind, _ in calls] == ["guarded", "guarded"]
    assert sum(travel for _, travel in calls) == pytest.approx(0.183) and max(t for _, t in calls) <= 0.15
