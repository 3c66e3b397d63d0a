"""The target's region weights: the gain counts the target, not the clutter or the free space."""

import numpy as np
import pytest

from core.errors import PerceptionError
from core.transforms import look_at
from perception.active import Budget, Costs, Selector
from perception.information_gain import expected_gains, view_bundle
from perception.occupancy import LogOdds, OccupancyGrid
from perception.target_region import TargetRegion

K = np.array([[252.4, 0, 257.3], [0, 252.5, 258.8], [0, 0, 1]])
BOX_LO, BOX_HI = np.array([0.04, -0.04, 0.0]), np.array([0.12, 0.04, 0.16])  # the target's segment box
CLUTTER_LO, CLUTTER_HI = np.array([-0.15, -0.15, 0.0]), np.array([-0.01, 0.15, 0.16])


def _grid():
    return OccupancyGrid([-0.15, -0.15, 0.0], [0.15, 0.15, 0.2], 0.005, prior=0.2, clamp=6.0)


def _clutter_points(step=0.005):
    axes = [np.arange(lo, hi, step) for lo, hi in zip(CLUTTER_LO, CLUTTER_HI)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    on_surface = np.any(np.isclose(g, CLUTTER_LO, atol=step) | np.isclose(g, CLUTTER_HI - step, atol=step), axis=1)
    return g[on_surface]


def test_weights_are_one_in_the_box_fall_off_outside_and_zero_on_clutter():
    grid = _grid()
    region = TargetRegion(grid, BOX_LO, BOX_HI, falloff_m=0.01, obstacle_points=_clutter_points())
    w = region.flat()
    at = lambda p: w[grid.cell_index(np.array([p]))[0]]  # noqa: E731
    assert at([0.08, 0.0, 0.08]) == pytest.approx(1.0)
    assert at([0.08 + 0.04 + 0.0125, 0.0, 0.08]) == pytest.approx(np.exp(-0.5 * 1.25 ** 2), abs=0.1)
    assert at([-0.15 + 0.0025, 0.0, 0.08]) == 0.0  # a clutter surface cell
    region.mark_clutter(np.array([[0.08, 0.0, 0.08]]))
    assert at([0.08, 0.0, 0.08]) == 0.0
    region.mark_target(np.array([[0.08, 0.0, 0.08], [0.0, 0.1, 0.1]]))
    assert at([0.08, 0.0, 0.08]) == 1.0 and at([0.0, 0.1, 0.1]) == 1.0  # seen target points grow the region


def test_known_free_cells_count_for_nothing():
    grid = _grid()
    region = TargetRegion(grid, BOX_LO, BOX_HI, falloff_m=0.01)
    cell = grid.cell_index(np.array([[0.08, 0.0, 0.08]]))[0]
    assert region.gain_weights(0.05)[cell] == 1.0
    grid.update_cells(np.array([cell]), -2.5)  # observed free once: P = 0.02, still 0.14 bits of entropy
    assert region.gain_weights(0.05)[cell] == 0.0


def test_bad_boxes_are_refused_by_name():
    with pytest.raises(PerceptionError, match="target box"):
        TargetRegion(_grid(), BOX_HI, BOX_LO, falloff_m=0.01)
    with pytest.raises(PerceptionError, match="falloff_m"):
        TargetRegion(_grid(), BOX_LO, BOX_HI, falloff_m=0.0)


def test_the_first_view_of_an_opaque_target_in_clutter_looks_at_the_target():
    """Two views of the same box: one onto the clutter's big unknown block, one onto the target.
    Counting every cell of a fresh grid (the old gain), the clutter's side holds more entropy
    and wins; with the clutter's surface occupied (as run_exploration seeds the grid from the
    segmentation) and the gain weighted by the target's region, the view onto the target does."""
    fresh, seeded = _grid(), _grid()
    seeded.mark_occupied(_clutter_points(), LogOdds(-2.5, 4.0).occupied)
    region = TargetRegion(seeded, BOX_LO, BOX_HI, falloff_m=0.01, obstacle_points=_clutter_points())
    onto_clutter = look_at([-0.45, 0.0, 0.45], [-0.08, 0.0, 0.08])
    onto_target = look_at([0.45, 0.30, 0.35], [0.08, 0.0, 0.08])
    views = [view_bundle(fresh, T, K, (512, 512), 2.88, 900) for T in (onto_clutter, onto_target)]
    costs = Costs(view=2.0, touch=10.0, transparent_view_weight=0.002, min_net_gain=5.0)
    pick = lambda g: Selector("active", Budget(1, 0), costs, False, np.random.default_rng(0)).choose(g, [])  # noqa: E731
    unweighted = expected_gains(fresh, views)
    weighted = expected_gains(seeded, views, region.gain_weights(0.05))
    assert pick(unweighted).index == 0  # the old gain: the box's clutter side
    choice = pick(weighted)
    assert choice.kind == "view" and choice.index == 1
