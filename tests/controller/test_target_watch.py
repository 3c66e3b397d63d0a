"""The touching phases' watch on the target: a top view before the touches and one after."""

from contextlib import contextmanager

import numpy as np
import pytest

from controller.phases.declutter.devices import sim_devices
from controller.phases.target_watch import check_still, moved_during, top_view
from controller.safety import LimitViolation
from perception.target_motion import TargetMoved
from perception.target_selector import make_target_selector
from tests.declutter_scenes import cell_with, sim_config, target_box


@contextmanager
def watching():
    """(config, cell, declutter devices, selector, the first top view) of a lone target."""
    config = sim_config()
    cell = cell_with(config, target_box())
    with cell:
        view = sim_devices(cell, config)
        selector = make_target_selector(config.declutter.target_selector, view.target_mask_source)
        yield config, cell, view, selector, top_view(view, config, selector)


def test_a_target_pushed_between_the_two_top_views_is_caught_and_a_still_one_is_not():
    with watching() as (config, cell, view, selector, before):
        assert before.sighting is not None and len(before.sighting.points) > 100
        check_still(view, config, selector, before, "a test")  # nothing moved: no error
        T = cell.world.target.T_world_object.copy()
        T[0, 3] += 0.03  # an unfelt push of 3 cm
        cell.world.set_pose("target", T)
        with pytest.raises(TargetMoved, match=r"(moved 3\d mm|left \d+% of where it was seen) .*during a test"):
            check_still(view, config, selector, before, "a test")


def test_the_second_top_view_goes_back_through_home_when_the_direct_way_is_refused():
    # From the last exploration view the Panda's joint path to the top view can meet its own camera.
    with watching() as (config, cell, view, selector, before):
        move_joints, calls = view.panda.move_joints, []

        def refuse_once(q, *args, **kwargs):
            calls.append(np.array(q, float))
            if len(calls) == 1:
                raise LimitViolation("panda: the path meets the camera (test)", quantity="collision", value=1, limit=0)
            return move_joints(q, *args, **kwargs)

        view.panda.move_joints = refuse_once
        check_still(view, config, selector, before, "a test")
    assert len(calls) == 3 and np.allclose(calls[1], config.supervisor.panda_home_q)
    assert np.allclose(calls[2], before.q)


@pytest.mark.parametrize("policy", ["flag", "retry"])
def test_a_move_is_flagged_or_fails_the_phase_as_the_config_says(policy):
    with watching() as (config, cell, view, selector, before):
        config.exploration.on_target_moved = policy
        assert moved_during(view, config, selector, before, "a test") == ""
        T = cell.world.target.T_world_object.copy()
        T[1, 3] += 0.03
        cell.world.set_pose("target", T)
        if policy == "flag":
            assert "during a test" in moved_during(view, config, selector, before, "a test")
        else:
            with pytest.raises(TargetMoved):
                moved_during(view, config, selector, before, "a test")
