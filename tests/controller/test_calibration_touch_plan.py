"""The calibration's touch lines on a clamped object: the pad must meet it first, also with the seen
outline a few millimetres off; and the object's region is the object, not the table's stray returns."""

import numpy as np
import pytest

from calibration.plan import localise, main_cluster, seen_surface
from controller.phases.calibrate.touches import COARSE, FINE, pad_meets_first
from core.transforms import apply, make_T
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
    assert pad_meets_first(c, _turned_box(c, 0.0), 0.005, FINE) == pytest.approx(0.05, abs=0.002)
    # Before the touches have found the object, it may be so far off that the corner lands beside the pad.
    assert pad_meets_first(c, _turned_box(c, 0.0), 0.005, COARSE) is None
    across = np.unique(np.round(c.pad_points[:, 1], 6))  # the line runs along x: across the pad is y
    pad_edge = across.max() + (across[1] - across[0]) / 2  # its samples stand in the middles of their squares
    inside_but_near_edge = pad_edge - FINE.across_m / 2
    # The corner lands on the pad as seen, but as far off as the seen object may be it lands beside it.
    assert pad_meets_first(c, _turned_box(c, inside_but_near_edge), 0.005, FINE) is None
    assert pad_meets_first(c, _turned_box(c, inside_but_near_edge), 0.005, FINE.__class__(0.0, 0.0)) is not None


def test_a_wall_met_face_on_is_touched_where_it_stands(setup):  # noqa: F811
    c = _line(setup)
    face_x = float(c.pad_points[:, 0].max())
    wall = _box_solid([face_x + 0.04 + 0.03, c.start[1]], [0.06, 0.2], 0.0, float(c.start[2]) + 0.012)
    assert pad_meets_first(c, wall, 0.005, COARSE) == pytest.approx(0.04, abs=0.002)


def _box_top(half_x, half_y, z, pitch=0.001):
    x, y = np.meshgrid(np.arange(-half_x, half_x + 1e-9, pitch), np.arange(-half_y, half_y + 1e-9, pitch))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def test_the_seen_top_is_carried_down_its_outline_only():
    surface, normals = seen_surface(_box_top(0.03, 0.02, 0.1), 0.07)
    walls = surface[normals[:, 2] == 0]
    assert walls[:, 2].min() == pytest.approx(0.07) and walls[:, 2].max() < 0.1
    # Every wall point stands on the outline, none inside it.
    assert np.all((np.abs(walls[:, 0]) >= 0.029) | (np.abs(walls[:, 1]) >= 0.019))
    # Their normals point out: on the +x wall along +x, on the -y wall along -y.
    n = normals[normals[:, 2] == 0]
    side_x = (walls[:, 0] > 0.0295) & (np.abs(walls[:, 1]) < 0.015)  # off the corners (there: 45 deg)
    side_y = (walls[:, 1] < -0.0195) & (np.abs(walls[:, 0]) < 0.025)
    assert np.all(n[side_x, 0] > 0.9) and np.all(n[side_y, 1] < -0.9)


def test_the_seen_surface_is_moved_to_where_the_touches_found_it():
    top = _box_top(0.05, 0.04, 0.12)
    surface, normals = seen_surface(top, 0.09)
    truth = make_T(np.array([[np.cos(0.05), -np.sin(0.05), 0], [np.sin(0.05), np.cos(0.05), 0], [0, 0, 1]]),
                   [0.012, -0.008, -0.002])  # the object really stands 14 mm and 3 deg off, 2 mm lower
    rng = np.random.default_rng(5)
    # Contacts on three walls and the top, where the object really is (a few per touch, 0.2 mm noise).
    local = np.vstack([np.column_stack([np.full(8, 0.05), rng.uniform(-0.03, 0.03, 8), rng.uniform(0.1, 0.115, 8)]),
                       np.column_stack([rng.uniform(-0.04, 0.04, 8), np.full(8, -0.04), rng.uniform(0.1, 0.115, 8)]),
                       np.column_stack([np.full(8, -0.05), rng.uniform(-0.03, 0.03, 8), rng.uniform(0.1, 0.115, 8)]),
                       np.column_stack([rng.uniform(-0.04, 0.04, (10, 2)), np.full(10, 0.12)])])
    contacts = apply(truth, local) + rng.normal(0, 0.0002, local.shape)
    facing = np.repeat([[1.0, 0, 0], [0, -1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]], [8, 8, 8, 10], axis=0)
    C, rms = localise(surface, normals, contacts, facing)
    probe = np.array([[0.05, 0.04, 0.12], [-0.05, -0.04, 0.12], [0.05, -0.04, 0.1]])
    assert np.abs(apply(C, probe) - apply(truth, probe)).max() < 0.001 and rms < 0.001


def test_the_object_is_its_largest_cluster_not_the_stray_table_returns():
    rng = np.random.default_rng(3)
    box = np.column_stack([rng.uniform(0.0, 0.08, (3000, 2)), rng.uniform(0.14, 0.15, 3000)])
    stray = np.column_stack([rng.uniform(-0.15, 0.15, (120, 2)), rng.uniform(0.006, 0.01, 120)])
    keep = main_cluster(np.vstack([box, stray]))
    kept = np.vstack([box, stray])[keep]
    assert keep[:3000].all() and keep[3000:].sum() <= 5  # a stray point may lie right under the box's edge
    assert kept[:, :2].min() > -0.011 and kept[:, :2].max() < 0.091


def test_a_top_whose_returns_are_scattered_is_told_from_an_opaque_one():
    from calibration.plan import top_cover

    rng = np.random.default_rng(2)
    opaque = _box_top(0.04, 0.03, 0.1, pitch=0.0018) + rng.normal(0, 0.0003, (1, 3)) * [1, 1, 0]
    glass = opaque[rng.random(len(opaque)) < 0.3]  # a third of the pixels return from the glass, scattered
    assert top_cover(opaque) > 0.7 and top_cover(glass) < 0.45
    # An open mug's rim: a ring of returns round an empty opening is opaque, not scattered.
    r = np.hypot(opaque[:, 0], opaque[:, 1])
    ring = opaque[(r > 0.022) & (r < 0.028)]
    assert top_cover(ring) > 0.7
