"""The touching phases' watch on the target: a top view before the touches and one after."""

import numpy as np
import pytest

from controller.phases.declutter.devices import sim_devices
from controller.phases.target_watch import check_still, top_view
from perception.target_motion import TargetMoved
from perception.target_selector import make_target_selector
from tests.declutter_scenes import cell_with, sim_config, target_box


def test_a_target_pushed_between_the_two_top_views_is_caught_and_a_still_one_is_not():
    config = sim_config()
    cell = cell_with(config, target_box())
    with cell:
        view = sim_devices(cell, config)
        selector = make_target_selector(config.declutter.target_selector, view.target_mask_source)
        before, seg = top_view(view, config, selector)
        assert before is not None and len(before.points) > 100
        check_still(view, config, selector, before, "a test")  # nothing moved: no error
        T = cell.world.target.T_world_object.copy()
        T[0, 3] += 0.03  # an unfelt push of 3 cm
        cell.world.set_pose("target", T)
        with pytest.raises(TargetMoved, match=r"(moved 3\d mm|left \d+% of where it was seen) .*during a test"):
            check_still(view, config, selector, before, "a test")
