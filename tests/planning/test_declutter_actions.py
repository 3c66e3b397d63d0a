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


def covering(obj, bottom_m):
    """``obj`` seen covering the target, the lowest of its seen surface at ``bottom_m``."""
    obj.covers_target, obj.bottom_m = True, bottom_m
    return obj


def test_a_thin_lid_on_a_hidden_target_is_not_grasped_below_its_own_bottom(ctx):
    # The lid (6 mm, top at 0.265 m) covers the target, of which only a low sliver (0.18 m) is seen: the
    # target's top is hidden just under the lid. A grasp 25 mm below the lid's top closed on the target and
    # carried it away (bench seed 4, before the fix): the fingertips must stay above the lid's seen bottom.
    target = box("target", (0.0, -0.045), (0.02, 0.01), 0.18)
    lid_ = covering(box("lid", (0.0, 0.0), (0.07, 0.11), 0.265), bottom_m=0.261)
    plan, why = plan_removal(lid_, [target], target, ctx)
    assert plan is not None and plan.kind == "grasp", why
    assert 0.261 - 1e-9 <= plan.detail["tip_z_m"] <= 0.265 - 0.003 + 1e-9  # its edge pinched, above its bottom
    lift = next(s for s in plan.steps if s.label == "lift").T_world_gripper
    np.testing.assert_allclose(lift[:2, 3], plan.steps[2].T_world_gripper[:2, 3])  # lifted straight up
    tilted = covering(box("tilted", (0.0, 0.0), (0.07, 0.11), 0.265), bottom_m=0.20)
    tilted.points[:, 2] = 0.20 + (tilted.points[:, 1] + 0.055) / 0.11 * 0.065  # a seen face sloping 65 mm
    grasp, why = plan_grasp(tilted, [target], ctx, target)
    assert grasp is None or grasp.detail["tip_z_m"] >= 0.20 - 1e-9


def test_a_flat_top_on_another_object_is_pinched_deep_enough_to_hold_it(ctx):
    # A bottle's cap (30 mm, seen top 0.268 m) segmented apart from its body (seen top 0.19 m): flat, so
    # pinched by its edge; a top view reads flat tops 1-3 mm high, and a 3 mm bite closed on air ten
    # times in the main job. Off the target the fingertips go LID_GRIP_M (12 mm) down, above the body.
    body = box("body", (0.12, 0.0), (0.07, 0.07), 0.19)
    cap = box("cap", (0.12, 0.0), (0.03, 0.03), 0.268)
    target = box("target", (-0.05, 0.0), (0.06, 0.06), 0.1)
    target.is_target = True
    plan, why = plan_removal(cap, [body, target], target, ctx)
    assert plan is not None and plan.kind == "grasp", why
    assert plan.detail["tip_z_m"] == pytest.approx(0.268 - 0.012, abs=1e-6)
    low_body = box("body", (0.12, 0.0), (0.07, 0.07), 0.26)  # a body just under the cap: never reached
    plan, why = plan_removal(cap, [low_body, target], target, ctx)
    assert plan is None or plan.detail["tip_z_m"] >= 0.26 + 0.004 - 1e-9


def test_a_flat_top_seen_over_the_target_is_pinched_to_its_seen_bottom_not_3_mm(ctx):
    # A can standing by the target, read as lying on it: its flat top was pinched 3 mm under its
    # seen level (1 mm under its true one), the jaws slid over its edge, and the closed fingers inside
    # its top protective-stopped the UR5 (make run, protocol stack). Its sides show down to 0.10 m.
    target = box("target", (0.0, -0.05), (0.07, 0.07), 0.119)
    target.is_target = True
    can = covering(box("can", (0.0, 0.0), (0.06, 0.06), 0.152), bottom_m=0.10)
    plan, why = plan_removal(can, [target], target, ctx)
    assert plan is not None and plan.kind == "grasp", why
    assert plan.detail["tip_z_m"] == pytest.approx(0.152 - 0.012, abs=1e-6)  # above the target's top + 4 mm


def test_an_action_kind_spent_on_an_object_is_not_planned_again(ctx):
    b = box("b", (0.12, 0.0), (0.04, 0.09), 0.08)
    plan, why = plan_removal(b, [], None, ctx, spent=("grasp",))
    assert plan is not None and plan.kind == "push", why
    plan, why = plan_removal(b, [], None, ctx, spent=("grasp", "push"))
    assert plan is None and "grasp failed 2 times" in why and "push failed 2 times" in why


def test_a_sweep_off_the_target_passes_under_the_lid_not_through_the_targets_hidden_top(ctx):
    # The target's seen top (a sliver, 0.15 m) is far below its true top under the lid: sweeping 4 mm over
    # the seen top would drive the fingers into the target. The sweep goes just under the lid's seen surface.
    target = box("target", (0.0, -0.05), (0.02, 0.01), 0.15)
    lid_ = covering(box("lid", (0.0, 0.0), (0.16, 0.16), 0.233), bottom_m=0.229)
    plan, why = plan_push(lid_, [target], target, ctx)
    assert plan is not None, why
    assert 0.229 - 1e-9 <= plan.detail["tip_z_m"] <= 0.233 - 0.002 + 1e-9


def test_an_object_on_the_target_that_is_not_flat_is_not_swept_over_it(ctx):
    target = box("target", (0.0, 0.0), (0.06, 0.06), 0.10)
    slab = covering(box("slab", (0.0, 0.03), (0.16, 0.08), 0.16), bottom_m=0.05)  # a slab leaning over it
    slab.points[:, 2] = 0.05 + (slab.points[:, 1] - slab.points[:, 1].min()) / 0.08 * 0.11  # its seen face slopes
    plan, why = plan_push(slab, [target], target, ctx)
    assert plan is None and "not flat" in why


def test_the_fingers_own_sweep_keeps_clear_of_the_target(ctx):
    # A narrow bar beside the target: the bar's own path may keep 10 mm from the target while the 32 mm
    # wide fingers behind it would graze the target.
    target = box("target", (0.0, 0.0), (0.06, 0.06), 0.10)
    bar = box("bar", (0.0, 0.055), (0.05, 0.01), 0.06)
    plan, why = plan_push(bar, [target], target, ctx)
    if plan is None:
        return  # refusing is safe; what must never happen is a plan whose fingers pass the target
    g = ctx.gripper
    d = np.array(plan.detail["direction_xy"])
    sweep = plan.steps[2].T_world_gripper[:2, 3], plan.steps[3].T_world_gripper[:2, 3]
    x = np.array([-d[1], d[0]])
    corners = [c + a * d * g.finger.thickness + b * x * g.finger.width / 2 for c in sweep for a in (-1, 1)
               for b in (-1, 1)]
    assert polygon_distance(convex_footprint(np.array(corners)), target.footprint) >= 0.01 - 1e-6


def test_joint_moves_start_and_end_above_the_tallest_object_seen(ctx):
    # A low box beside a 0.29 m bottle: the old plans came down from 0.12 m above the box in joint space, with
    # the fingers' path through whatever stood between (bench seed 4: the fingers knocked the target over).
    low = box("low", (0.12, 0.0), (0.04, 0.06), 0.06)
    tall = box("tall", (0.12, 0.15), (0.06, 0.06), 0.29)
    tip = lambda T: T[2, 3] - ctx.tip_offset_m  # noqa: E731 - fingers point down
    grasp, why = plan_grasp(low, [tall], ctx)
    assert grasp is not None, why
    joint_moves = [s for s in grasp.steps if s.kind == "move" and not s.linear]
    assert joint_moves and all(tip(s.T_world_gripper) >= 0.29 + 0.05 - 1e-9 for s in joint_moves)
    push, why = plan_push(box("wide", (0.13, -0.02), (0.15, 0.16), 0.05), [tall], None, ctx)
    assert push is not None, why
    assert tip(push.steps[1].T_world_gripper) >= 0.29 + 0.05 - 1e-9 and tip(push.steps[-1].T_world_gripper) >= 0.34 - 1e-9


def test_no_finger_comes_down_over_an_object_of_unknown_height(ctx):
    # A glass target (no depth: placed from its mask on the table, height unknown) right where a finger of
    # the only fitting grasp would go down: before, its table-level points let the finger land on its top.
    obj = box("b", (0.10, 0.0), (0.04, 0.09), 0.08)
    glass = box("target", (0.10 + 0.045, 0.0), (0.02, 0.02), 0.0)
    glass.height_m = float("nan")
    plan, why = plan_grasp(obj, [glass], ctx)
    if plan is not None:
        c = np.array(plan.detail["closing_axis_xy"])
        assert abs(c[0]) < 0.5  # it closes along y, its fingers away from the glass
    plan, why = plan_push(obj, [glass], None, ctx)
    if plan is not None:
        start = plan.steps[2].T_world_gripper[:2, 3]
        assert polygon_distance(convex_footprint(start[None] + 0.03 * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])),
                                glass.footprint) > 0


def test_a_slanted_parallelogram_is_grasped_across_its_long_sides(ctx):
    """A slab leaning on the target shows a parallelogram top view (here 17 cm along its sides, 6 cm
    across them, its ends slanted 40 deg): its principal axes meet the long sides at an angle, so the
    jaws closing along them (or 15 deg turns of them) met two corners, never two faces, and every
    axis was refused; the closing axis across the long sides is tried first."""
    g = np.linspace(-0.5, 0.5, 25)
    uu, vv = np.meshgrid(g * 0.17, g * 0.06)
    shear = np.tan(np.radians(40.0))
    along, across = np.array([np.cos(0.35), np.sin(0.35)]), np.array([-np.sin(0.35), np.cos(0.35)])
    xy = np.outer(uu.ravel() + shear * vv.ravel(), along) + np.outer(vv.ravel(), across) + [0.10, 0.0]
    pts = np.column_stack([xy, np.full(len(xy), 0.12)])
    slab = SimpleNamespace(name="slab", points=pts, footprint=convex_footprint(xy), height_m=0.12)
    plan, why = plan_grasp(slab, [], ctx)
    assert plan is not None, why
    assert abs(np.array(plan.detail["closing_axis_xy"]) @ across) > np.cos(np.radians(3.0))
    assert plan.detail["width_m"] == pytest.approx(0.06, abs=0.003)


def test_a_lid_close_over_the_targets_seen_top_is_pinched_beside_it_lightly(ctx):
    """A 5 mm lid (seen top 0.2625 m, seen only from above: its seen bottom 1.5 mm under it) on a target
    whose rim shows at 0.2578 m: no sweep has the 7 mm it needs over that top, and a pinch above the top
    plus a finger margin is no bite at all, so nothing could be done (bench seeds 4 and 8). What it lies
    on is hidden under it, inside its footprint, and the jaws stop at its edge: fingers closing through
    seen-free space pinch it 5 mm under its level, lightly (a hard squeeze slides over a 3 mm edge). A
    seen rim in a finger's path keeps the fingers above the target's top."""
    target = box("target", (0.0, -0.02), (0.07, 0.02), 0.2578)
    target.is_target = True
    lid_ = covering(box("lid", (0.0, 0.0), (0.08, 0.06), 0.2625), bottom_m=0.261)
    lid_.level_m, lid_.flat_share = 0.2625, 1.0
    plan, why = plan_removal(lid_, [target], target, ctx)
    assert plan is not None and plan.kind == "grasp", why
    assert plan.detail["tip_z_m"] == pytest.approx(0.2625 - 0.005, abs=1e-6)
    assert plan.detail["force_n"] == ctx.declutter.pinch_force_n < ctx.declutter.grasp_force_n
    rim = box("rim", (0.0, 0.0), (0.11, 0.11), 0.2578)  # the target's rim all round, in every finger's path
    rim.is_target = True
    plan, why = plan_removal(lid_, [rim], rim, ctx)
    assert plan is None or plan.detail["tip_z_m"] >= 0.2578 + 0.004 - 1e-9


def test_no_finger_comes_down_over_the_targets_outline_below_what_covers_it(ctx):
    """Under a lid the target's seen top is a low sliver (0.10 m here; bench seed 5: 216 mm seen of 253),
    and a transparent lid shows no points: a finger closing across the object beside the target came
    down inside the target's outline, 2 cm over that sliver, onto the glass lid (protective stop). The
    target counts as high as the seen bottom of what covers it (0.15 m); the jaws close the other way."""
    target = box("target", (0.0, 0.0), (0.08, 0.08), 0.10)
    target.is_target = True
    lid_ = covering(box("lid", (-0.02, 0.0), (0.05, 0.05), 0.155), bottom_m=0.15)
    beside = box("beside", (0.07, 0.0), (0.04, 0.09), 0.17)
    plan, why = plan_grasp(beside, [target, lid_], ctx, target)
    assert plan is not None, why
    assert abs(plan.detail["closing_axis_xy"][1]) > 0.95  # along y: both fingers off the target's outline
