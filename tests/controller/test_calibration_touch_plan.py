"""The calibration's touch lines on a clamped object: the pad must meet it first, also with the seen
outline a few millimetres off; and the object's region is the object, not the table's stray returns."""

import numpy as np
import pytest

from calibration.plan import main_cluster
from controller.phases.calibrate.touches import SEEN_OFF_M, pad_meets_first, seen_solid
from tests.planning.test_touches import _box_solid, _candidates, setup  # noqa: F401  (the fixture)


def _line(setup):  # noqa: F811
    return next(c for c in _candidates(setup, np.zeros((0, 3))) if c.kind == "side" and c.direction[0] > 0.99)


def _turned_box(c, lateral_m):
    """A 3 cm box turned 45 deg, its near corner 5 cm ahead of the pad and ``lateral_m`` beside the line."""
    face_x = float(c.pad_points[:, 0].max())
    half = 0.03 / np.sqrt(2)
    return _box_solid([face_x + 0.05 + half, c.start[1] + lateral_m], [0.03, 0.03], np.pi / 4, float(c.start[2]) + 0.012)


def test_a_corner_on_the_line_is_touched_and_one_near_the_pads_edge_is_not(setup):  # noqa: F811
    c = _line(setup)
    assert pad_meets_first(c, _turned_box(c, 0.0), 0.005) == pytest.approx(0.05, abs=0.002)
    across = np.unique(np.round(c.pad_points[:, 1], 6))  # the line runs along x: across the pad is y
    pad_edge = across.max() + (across[1] - across[0]) / 2  # its samples stand in the middles of their squares
    inside_but_near_edge = pad_edge - SEEN_OFF_M / 2
    # The corner lands on the pad as seen, but 3 mm off it would land on the strip beside it.
    assert pad_meets_first(c, _turned_box(c, inside_but_near_edge), 0.005) is None


def test_a_wall_met_face_on_is_touched_where_it_stands(setup):  # noqa: F811
    c = _line(setup)
    face_x = float(c.pad_points[:, 0].max())
    wall = _box_solid([face_x + 0.04 + 0.03, c.start[1]], [0.06, 0.2], 0.0, float(c.start[2]) + 0.012)
    assert pad_meets_first(c, wall, 0.005) == pytest.approx(0.04, abs=0.002)


def test_a_seen_top_is_carried_down_as_walls():
    top = np.column_stack([np.random.default_rng(0).uniform(-0.02, 0.02, (200, 2)), np.full(200, 0.1)])
    solid = seen_solid(np.zeros((0, 3)), top, 0.07)
    assert solid[:, 2].min() == pytest.approx(0.07, abs=1e-9) and solid[:, 2].max() < 0.1
    assert np.abs(solid[:, :2]).max() <= 0.021


def test_the_object_is_its_largest_cluster_not_the_stray_table_returns():
    rng = np.random.default_rng(3)
    box = np.column_stack([rng.uniform(0.0, 0.08, (3000, 2)), rng.uniform(0.14, 0.15, 3000)])
    stray = np.column_stack([rng.uniform(-0.15, 0.15, (120, 2)), rng.uniform(0.006, 0.01, 120)])
    keep = main_cluster(np.vstack([box, stray]))
    kept = np.vstack([box, stray])[keep]
    assert keep[:3000].all() and keep[3000:].sum() <= 5  # a stray point may lie right under the box's edge
    assert kept[:, :2].min() > -0.011 and kept[:, :2].max() < 0.091
