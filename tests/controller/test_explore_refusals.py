"""Exploration skips a candidate whose way there SafeArm refuses, for views as for touches."""

import numpy as np

from config.loader import load_config, shipped_path
from controller.phases.explore import run_exploration
from controller.phases.explore_actions import sim_exploration_devices
from controller.phases.explore_oracle import oracle_target
from controller.safety import LimitViolation
from perception.active import Budget
from sim_fakes.world import SimCell


def test_a_view_whose_joint_path_leaves_the_workspace_is_skipped_not_fatal():
    # The view candidates are filtered by their end pose; the joint path from where the Panda stands
    # can still leave the workspace box (the main job's explore held on it: camera at y = 0.708 m).
    config = load_config(shipped_path("sim"))
    cell = SimCell(config, 0)
    rng = np.random.default_rng(0)
    with cell:
        dev = sim_exploration_devices(cell)
        move_joints, refused = dev.panda.move_joints, []

        def refuse_first(q, *args, **kwargs):
            if not refused:
                refused.append(np.array(q))
                raise LimitViolation("panda: move_joints takes the camera outside the workspace (test)",
                                     quantity="camera y", value=0.708, limit=0.7)
            return move_joints(q, *args, **kwargs)

        dev.panda.move_joints = refuse_first
        result = run_exploration(dev, oracle_target(cell, rng), strategy="uniform", budget=Budget(2, 0), rng=rng)
    assert result.refused_views == 1
    views = [s for s in result.steps if s.kind == "view"]
    assert len(views) == 2  # the budget is still spent on two views that were taken
    assert not any(np.allclose(result.views[s.index].q, refused[0]) for s in views)
