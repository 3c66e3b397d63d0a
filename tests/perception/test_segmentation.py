"""Segmentation and the transparency heuristic on the simulated camera's top view."""

import numpy as np
import pytest

from controller.phases.declutter.devices import sim_devices
from controller.phases.declutter.run import move_to_top_view
from core.errors import PerceptionError
from perception.segmentation import fit_table_plane, segment_top_view
from perception.transparency import assess_transparency, box_iou
from sim_fakes.world.shapes import make_shape
from sim_fakes.world.world import SimObject
from tests.declutter_scenes import cell_with, rgb, separated_boxes, sim_config, target_box
from tests.sim_helpers import box_object


def top_view(cell, config):
    with cell:
        move_to_top_view(sim_devices(cell, config), config)
        frame = cell.camera.capture()
        return frame, cell.T_world_camera(), cell.camera.last_truth


def segment(config, frame, T_world_camera, truth, **kw):
    mask = truth.instance == truth.object_names.index("target") + 1
    return segment_top_view(frame.depth, frame.colour, config.camera.intrinsics.K(), frame.depth_scale, T_world_camera,
                            mask, config.declutter, depth_min_m=config.camera.depth_min_m,
                            depth_max_m=config.camera.depth_max_m,
                            distortion=config.camera.intrinsics.distortion, **kw), mask


@pytest.fixture(scope="module")
def separated():
    config = sim_config()
    cell = cell_with(config, *separated_boxes())
    return (config, cell) + top_view(cell, config)


def test_well_separated_objects_match_the_true_masks(separated):
    config, cell, frame, T_wc, truth = separated
    seg, _ = segment(config, frame, T_wc, truth)
    assert abs(seg.plane.normal[2]) > 0.999 and abs(seg.plane.offset) < 0.003
    valid = frame.depth > 0
    names = []
    for obs in seg.all_objects:
        mine = np.zeros(frame.depth.shape, bool)
        mine[obs.pixels[:, 0], obs.pixels[:, 1]] = True
        ids, counts = np.unique(truth.instance[mine], return_counts=True)
        best = int(ids[np.argmax(counts)])
        name = truth.object_names[best - 1]
        truth_mask = (truth.instance == best) & valid
        iou = (mine & truth_mask).sum() / (mine | truth_mask).sum()
        assert iou >= 0.9, (name, iou)
        true_top = cell.world.object(name).world_bounds()[1][2]
        assert obs.height_m == pytest.approx(true_top, abs=0.006), name
        names.append(name)
    assert sorted(names) == ["b1", "b2", "b3", "target"]


def test_instance_mask_replaces_clustering(separated):
    config, cell, frame, T_wc, truth = separated
    seg, _ = segment(config, frame, T_wc, truth, instance_mask=truth.instance * (truth.instance > 1))
    assert len(seg.objects) == 3


def test_footprint_and_box_of_a_known_box(separated):
    config, cell, frame, T_wc, truth = separated
    seg, _ = segment(config, frame, T_wc, truth)
    b3 = min(seg.objects, key=lambda o: np.linalg.norm(o.centroid[:2] - [0.02, -0.17]))
    assert b3.obb_centre[:2] == pytest.approx([0.02, -0.17], abs=0.006)
    assert sorted(2 * b3.obb_half_extents[:2]) == pytest.approx([0.04, 0.04], abs=0.008)


def test_transparency_of_an_opaque_and_a_transparent_target():
    config = sim_config()
    results = {}
    for material in ("opaque", "transparent"):
        cell = cell_with(config, target_box(material=material))
        frame, T_wc, truth = top_view(cell, config)
        mask = truth.instance == truth.object_names.index("target") + 1
        seg, _ = segment(config, frame, T_wc, truth)
        results[material] = assess_transparency(mask, frame.depth, config.declutter.transparency_iou_threshold,
                                                surface=seg.target_surface)
        assert seg.target is not None and seg.target.has_depth == (material == "opaque")
    # grazing sides lose some depth: high, not perfect
    assert not results["opaque"].transparent and results["opaque"].iou > 0.75
    assert results["transparent"].transparent and results["transparent"].iou == 0.0


def mug_target(material: str) -> SimObject:
    """An open mug (category mug, mid-range parameters) upright at the table centre."""
    shape = make_shape("mug", np.random.default_rng(3), scale_range=None)
    return SimObject("target", "target", shape, material, rgb(0.2, 0.3, 0.8), np.eye(4))


@pytest.mark.parametrize("material", ["opaque", "transparent"])
def test_an_open_mug_seen_from_above_is_judged_by_its_material(material):
    # From the top view an opaque mug returns its rim (a ring one or two pixels wide), its inner
    # wall and its floor, which reads near the table: the floor is not the target's surface
    # height, and a patch filter 3 px wide erased the rim, so an opaque mug was called
    # transparent (IoU 0.30 on the main job's mug).
    config = sim_config()
    cell = cell_with(config, mug_target(material))
    frame, T_wc, truth = top_view(cell, config)
    seg, mask = segment(config, frame, T_wc, truth)
    result = assess_transparency(mask, frame.depth, config.declutter.transparency_iou_threshold,
                                 surface=seg.target_surface)
    assert result.transparent == (material == "transparent"), result
    if material == "opaque":
        assert result.iou > 0.75


def test_an_open_mugs_body_axis_comes_from_its_rim_not_its_points_or_box():
    # Side touches aim at this axis. The top view sees the mug's far inner wall most and a handle
    # widens its box: the median of its points lay 32 mm off the axis, and a line aimed there met the
    # wall under the finger's bare edge and slid the mug away unfelt.
    config = sim_config()
    cell = cell_with(config, mug_target("opaque"))
    frame, T_wc, truth = top_view(cell, config)
    seg, _ = segment(config, frame, T_wc, truth)
    axis = cell.world.target.T_world_object[:2, 3]
    assert np.linalg.norm(seg.target_axis_xy - axis) < 0.006
    assert np.linalg.norm(np.median(seg.target.points[:, :2], axis=0) - axis) > 0.01  # what it replaced


def test_a_target_whose_lower_part_reads_as_table_is_opaque_by_its_surface_share():
    # Pipeline scene 0: an opaque wine glass under a leaning slab, its stem and foot reading near the
    # table: the box of its surfaces covered its top only (IoU 0.29) and it was called transparent,
    # so explore took no view. 40 % of this mask returns one connected surface, in its top rows.
    mask = np.zeros((40, 40), bool)
    mask[5:35, 10:30] = True
    surface = np.zeros_like(mask)
    surface[5:17, 10:30] = True
    depth = np.full(mask.shape, 0.6)
    result = assess_transparency(mask, depth, 0.5, surface=surface)
    assert result.iou < 0.5 and result.surface_share == pytest.approx(0.4) and not result.transparent
    scatter = mask & (np.random.default_rng(0).random(mask.shape) < 0.2)  # glass's mixed returns
    assert assess_transparency(mask, depth, 0.5, surface=scatter).transparent


def test_bad_input_names_the_problem():
    with pytest.raises(PerceptionError, match="table plane needs"):
        fit_table_plane(np.zeros((2, 3)), threshold_m=0.005, iterations=10)
    with pytest.raises(PerceptionError, match="empty"):
        assess_transparency(np.zeros((4, 4), bool), np.zeros((4, 4)), 0.5)
    assert box_iou((0, 0, 9, 9), (0, 0, 9, 4)) == pytest.approx(0.5)


def test_a_transparent_object_is_found_without_depth():
    config = sim_config()
    glass = box_object("glass", (0.05, 0.05, 0.08), (0.13, 0.02), material="transparent", colour=(0.9, 0.9, 0.9))
    cell = cell_with(config, target_box(), glass)
    frame, T_wc, truth = top_view(cell, config)
    seg, _ = segment(config, frame, T_wc, truth)
    unseen = [o for o in seg.objects if not o.has_depth]
    assert len(unseen) == 1 and np.isnan(unseen[0].height_m)
    assert unseen[0].footprint.mean(axis=0) == pytest.approx([0.13, 0.02], abs=0.02)
    assert len(seg.objects) == 1  # nothing else: the glass has no depth, the target is the target


def test_a_tall_glass_target_keeps_the_fingers_out_of_where_it_may_stand():
    """A 24 cm glass target: its pixels' rays meet the table well beyond its base, so the footprint from
    them misses part of where it stands (a finger landed on such a target's top, bench seed 2); the
    keep-out region, the rays from the table up to UNSEEN_MAX_HEIGHT_M, holds all of its true footprint."""
    from core.polygons import contains
    from planning.declutter_actions import _unknown_height

    config = sim_config()
    glass = target_box((0.08, 0.06, 0.24), (0.12, -0.05), material="transparent")
    cell = cell_with(config, glass)
    frame, T_wc, truth = top_view(cell, config)
    seg, _ = segment(config, frame, T_wc, truth)
    assert seg.target is not None and not seg.target.has_depth
    corners = np.array([[0.12 + sx * 0.04, -0.05 + sy * 0.03] for sx in (-1, 1) for sy in (-1, 1)])
    assert not contains(seg.target.footprint, corners).all()  # the rays' table points alone misplace it
    keep_out = _unknown_height([seg.target])[0]
    assert contains(keep_out, corners).all()
