"""Explore after a force-guard stop, and a target seen without depth."""

from types import SimpleNamespace

import numpy as np

from controller.phases.explore import BLOCKED_NEAR_M, exploration_target, near_blocked
from core.transforms import make_T


def _touch(x, y, z):
    return SimpleNamespace(T_world_gripper_start=make_T(np.eye(3), [x, y, z]))


def test_touches_starting_where_one_was_blocked_are_left_out_at_any_height():
    # Bench scene 0: four touches of different pads and heights from one start, each stopped by
    # the same unseen neighbour before the first was ruled out.
    touches = [_touch(0.179, 0.031, 0.264), _touch(0.179, 0.031, 0.234), _touch(0.185, 0.03, 0.30),
               _touch(0.179 + BLOCKED_NEAR_M + 0.005, 0.031, 0.264), _touch(-0.1, 0.0, 0.264)]
    assert near_blocked(touches, []).tolist() == [False] * 5
    assert near_blocked(touches, [np.array([0.179, 0.031, 0.264])]).tolist() == [True, True, True, False, False]


def test_a_target_seen_in_colour_only_gets_a_box_up_to_the_unseen_height(sim_config):
    # A glass target: its segment has no depth, its box lay flat on the table (lo z = hi z = 0) and
    # explore failed on it ("give two 3-vectors with lo < hi").
    target = SimpleNamespace(obb_centre=np.array([0.02, -0.03, 0.0]), obb_half_extents=np.array([0.04, 0.05, 0.0]),
                             obb_axes=np.eye(3), has_depth=False, points=np.zeros((0, 3)))
    seg = SimpleNamespace(target=target, objects=[target], target_axis_xy=None)
    found = exploration_target(seg, sim_config, SimpleNamespace(mask=lambda c: None), transparent=True)
    assert found.box_lo[2] == 0.0 and found.box_hi[2] == sim_config.exploration.unseen_target_height_m
    assert np.all(found.region_hi > found.region_lo + 0.05)
