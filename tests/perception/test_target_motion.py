"""The target's displacement between two top views, from its seen points."""

import numpy as np
import pytest

from perception.target_motion import target_shift_m


def box_points(centre=(0.0, 0.0), n=50):
    """A 6 cm box's top and one side as a top view sees them (world, m)."""
    g = np.linspace(-0.03, 0.03, n)
    x, y = np.meshgrid(g, g)
    top = np.column_stack([x.ravel() + centre[0], y.ravel() + centre[1], np.full(x.size, 0.10)])
    xs, zs = np.meshgrid(g, np.linspace(0.06, 0.10, 12))
    side = np.column_stack([xs.ravel() + centre[0], np.full(xs.size, -0.03 + centre[1]), zs.ravel()])
    return np.vstack([top, side])


@pytest.mark.parametrize("shift", [0.015, 0.03, 0.08])
def test_a_moved_target_reads_its_shift(shift):
    rng = np.random.default_rng(1)
    before = box_points() + rng.normal(0, 0.002, (len(box_points()), 3))
    after = box_points((shift, 0.0)) + rng.normal(0, 0.002, (len(box_points()), 3))
    assert target_shift_m(before, after) == pytest.approx(shift, rel=0.25)


def test_noise_and_a_newly_uncovered_part_read_as_still():
    rng = np.random.default_rng(2)
    before = box_points()[::2] + rng.normal(0, 0.002, (len(box_points()[::2]), 3))
    after = np.vstack([box_points(), box_points((0.0, 0.06))]) + rng.normal(0, 0.002, (2 * len(box_points()), 3))
    assert target_shift_m(before, after) < 0.004


def test_a_target_carried_away_is_judged_by_its_mask_and_too_few_points_read_nan():
    from perception.target_motion import vacated_share

    assert np.isnan(target_shift_m(box_points(), box_points((0.45, -0.2))))  # nothing to align
    assert np.isnan(target_shift_m(box_points()[:20], box_points()))  # a sliver judges nothing
    before = np.zeros((50, 50), bool)
    before[10:20, 10:20] = True
    depth = np.full((50, 50), 0.5)
    gone = np.zeros_like(before)
    gone[30:40, 30:40] = True
    grown = before.copy()
    grown[10:25, 5:20] = True
    covered_depth = depth.copy()
    covered_depth[10:20, 10:15] = 0.3  # something nearer now hides half of it
    half_hidden = before.copy()
    half_hidden[10:20, 10:15] = False
    assert vacated_share(before, gone, depth, depth) == 1.0
    assert vacated_share(before, grown, depth, depth) == 0.0
    assert vacated_share(before, half_hidden, depth, covered_depth) == 0.0


def test_points_hidden_behind_something_moved_in_front_are_left_out():
    """A pushed neighbour now covers half of what was seen of the target (bench seed 4, baseline: the
    target read as moved 67 mm and the phase held, while it had not moved at all)."""
    from perception.target_motion import unoccluded

    points = box_points()
    pixels = np.column_stack([np.arange(len(points)) % 100, np.arange(len(points)) // 100])
    before = np.full((100, 100), 0.55)
    now = before.copy()
    now[:, :15] = 0.40  # something 15 cm nearer the camera over the first columns
    kept = unoccluded(points, pixels, before, now)
    assert len(kept) == np.count_nonzero(pixels[:, 1] >= 15)
    still = points[pixels[:, 1] >= 15]
    assert target_shift_m(kept, still) < 0.002 and target_shift_m(points, still) > 0.0  # the hidden part pulled


def test_a_sighting_counts_only_the_targets_points_above_the_table():
    """A target hidden under a lid and behind a slab showed 121 mask pixels at its foot, all table returns;
    once the lid was lifted its top showed, the alignment pulled those table points 26 mm onto it, and the
    phase held on a move that never happened (truth 0.0 mm). Points under ``min_height_m`` are the table's."""
    from types import SimpleNamespace

    from perception.segmentation import TablePlane
    from perception.target_motion import Sighting

    plane = TablePlane(np.array([0.0, 0.0, 1.0]), 0.0, 0)
    rng = np.random.default_rng(3)
    foot = np.column_stack([rng.uniform(-0.03, 0.03, (121, 2)), rng.normal(-0.002, 0.001, 121)])
    pixels = np.zeros((121, 2), int)
    depth, mask = np.zeros((4, 4)), np.zeros((4, 4), bool)
    hidden = Sighting.of(SimpleNamespace(points=foot, pixels=pixels), plane, 0.006, depth, mask)
    g = np.linspace(-0.03, 0.03, 40)
    xs, zs = np.meshgrid(g, np.linspace(0.0, 0.10, 40))
    side = np.column_stack([xs.ravel(), np.full(xs.size, -0.03), zs.ravel()])  # its side, down to the table
    top = np.vstack([box_points(), side])
    uncovered = Sighting.of(SimpleNamespace(points=top, pixels=np.zeros((len(top), 2), int)), plane, 0.006, depth, mask)
    assert len(hidden.points) == 0 and len(uncovered.points) == np.count_nonzero(top[:, 2] > 0.006)
    assert np.isnan(target_shift_m(hidden.points, uncovered.points))  # too few to judge, not a 26 mm move
    assert target_shift_m(foot, top) > 0.01  # the table returns alone read as a move
