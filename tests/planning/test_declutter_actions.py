"""Grasp and push planning: geometry, IK reachability and collision checks on hand-made objects."""

from types import SimpleNamespace

import numpy as np
import pytest

from config.loader import load_config, shipped_path
from core.polygons import convex_footprint, polygon_distance
from planning.declutter_actions import ActionContext, plan_grasp, plan_push, plan_removal
from planning.kinematics import load_ur5
from sim_fakes.world import UR5_HOME


@pytest.fixture(scope="module")
def ctx():
    c = load_config(shipped_path("sim"))
    return ActionContext(load_ur5(), c.geometry.T_world_ur5_base.matrix(), c.ur5.T_tool0_gripper.matrix(), c.gripper,
                         c.declutter, c.ur5.workspace, tuple(c.geometry.table.size_xy), UR5_HOME)


def box(name, centre_xy, size_xy, height, n=20):
    """A top-view observation of an axis-aligned box: its top surface points."""
    g = np.linspace(-0.5, 0.5, n)
    xx, yy = np.meshgrid(g * size_xy[0] + centre_xy[0], g * size_xy[1] + centre_xy[1])
    pts = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, height)])
    return SimpleNamespace(name=name, points=pts, footprint=convex_footprint(pts[:, :2]), height_m=height)


def test_grasp_closes_across_the_narrow_side(ctx):
    plan, why = plan_grasp(box("b", (0.12, 0.0), (0.04, 0.09), 0.08), [], ctx)
    assert plan is not None, why
    assert plan.kind == "grasp" and abs(plan.detail["closing_axis_xy"][0]) > 0.95  # closes along x (the 4 cm side)
    assert plan.detail["width_m"] == pytest.approx(0.04, abs=0.003)
    assert [s.label for s in plan.steps][:4] == ["open", "pre-grasp", "descend", "close"]


def test_too_wide_to_grasp_is_pushed_away_from_the_target(ctx):
    target = box("target", (0.0, 0.0), (0.06, 0.06), 0.1)
    wide = box("w", (0.13, 0.0), (0.15, 0.16), 0.05)
    assert plan_grasp(wide, [target], ctx)[0] is None
    plan, why = plan_removal(wide, [target], target, ctx)
    assert plan is not None and plan.kind == "push", why
    d = np.array(plan.detail["direction_xy"])
    assert d @ np.array([1.0, 0.0]) > 0.4  # away from the target, within the tried turns
    moved = wide.footprint + d * plan.detail["distance_m"]
    assert polygon_distance(convex_footprint(np.vstack([wide.footprint, moved])), target.footprint) >= 0.01


def test_a_neighbour_in_the_fingers_way_blocks_that_grasp(ctx):
    obj = box("b", (0.10, 0.0), (0.04, 0.09), 0.08)
    fence = [box(f"f{k}", xy, (0.01, 0.01), 0.12) for k, xy in
             enumerate([(0.10 + s * 0.045, y) for s in (-1, 1) for y in (-0.04, 0.0, 0.04)] +
                       [(x, s * 0.065) for s in (-1, 1) for x in (0.07, 0.10, 0.13)])]
    plan, why = plan_grasp(obj, fence, ctx)
    assert plan is None and "neighbour" in why


def test_out_of_reach_is_refused_with_the_reason(ctx):
    far = box("far", (0.58, 0.43), (0.04, 0.04), 0.05)
    plan, why = plan_removal(far, [], None, ctx)
    assert plan is None and ("IK" in why or "workspace" in why or "table" in why)


def test_a_lid_on_the_target_is_pushed_off_above_it(ctx):
    target = box("target", (0.0, 0.0), (0.06, 0.06), 0.10)
    lid = box("lid", (0.0, 0.0), (0.16, 0.16), 0.11)
    plan, why = plan_push(lid, [target], target, ctx)
    assert plan is not None, why
    assert plan.detail["tip_z_m"] > 0.10  # the fingers pass over the target's top
    thin = box("thin", (0.0, 0.0), (0.16, 0.16), 0.102)
    assert plan_removal(thin, [target], target, ctx)[0] is None  # no room above the target, too wide to grasp
