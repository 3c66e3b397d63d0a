"""The occupancy grid's sensor models and the expected information gain of virtual measurements."""

import numpy as np
import pytest

from core.errors import PerceptionError
from perception.information_gain import expected_gains, sweep_bundle, view_bundle
from perception.occupancy import LogOdds, OccupancyGrid

CAMERA = LogOdds(free=-2.0, occupied=2.5)


def _grid() -> OccupancyGrid:
    return OccupancyGrid([0.0, 0.0, 0.0], [0.1, 0.1, 0.1], 0.005, prior=0.2, clamp=6.0)


def _cell(grid, point) -> float:
    """The log-odds a cell gained over the prior."""
    return float(grid.log_odds.reshape(-1)[grid.cell_index(np.array([point]))[0]]) - grid.prior_log_odds


def test_camera_beam_frees_until_the_hit_occupies_it_and_leaves_behind_unknown():
    grid = _grid()
    # A beam along +x at y = z = 0.0525, entering at x = 0, returning at x = 0.06.
    grid.integrate([[-0.2, 0.0525, 0.0525]], [[1.0, 0.0, 0.0]], [0.26], [True], model=CAMERA, hit_halfwidth=0.002)
    for x in (0.0025, 0.02, 0.05):
        assert _cell(grid, [x, 0.0525, 0.0525]) == pytest.approx(CAMERA.free)
    assert _cell(grid, [0.0625 - 0.005, 0.0525, 0.0525]) == pytest.approx(CAMERA.occupied)  # the hit's cell
    for x in (0.07, 0.09):
        assert _cell(grid, [x, 0.0525, 0.0525]) == 0.0  # behind the surface: unknown
    assert _cell(grid, [0.03, 0.03, 0.0525]) == 0.0  # off the beam: untouched


def test_wider_depth_noise_occupies_more_cells_along_the_beam():
    narrow, wide = _grid(), _grid()
    for grid, half in ((narrow, 0.001), (wide, 0.012)):
        grid.integrate([[-0.2, 0.0525, 0.0525]], [[1.0, 0.0, 0.0]], [0.26], [True], model=CAMERA,
                       hit_halfwidth=half)
    assert (wide.log_odds > 0).sum() > (narrow.log_odds > 0).sum() > 0


def test_a_beam_without_a_return_frees_its_length_and_no_more():
    grid = _grid()
    grid.integrate([[0.0025, 0.0525, 0.0525]], [[1.0, 0.0, 0.0]], [0.05], [False], model=CAMERA)
    assert _cell(grid, [0.04, 0.0525, 0.0525]) < 0
    assert _cell(grid, [0.08, 0.0525, 0.0525]) == 0.0


def test_one_scan_updates_a_cell_once_and_a_hit_wins_over_a_crossing():
    grid = _grid()
    origins = np.tile([-0.2, 0.0525, 0.0525], (50, 1))
    dirs = np.tile([1.0, 0.0, 0.0], (50, 1))
    lengths = np.full(50, 0.26)
    lengths[0] = 0.30  # one beam crosses the cell the others hit
    grid.integrate(origins, dirs, lengths, np.ones(50, bool), model=CAMERA, hit_halfwidth=0.001)
    assert _cell(grid, [0.02, 0.0525, 0.0525]) == pytest.approx(CAMERA.free)  # once, not 50 times
    assert _cell(grid, [0.0625 - 0.005, 0.0525, 0.0525]) == pytest.approx(CAMERA.occupied)


def test_touch_occupies_the_contact_and_frees_the_corridor():
    grid = _grid()
    pad = np.array([[0.0025, y, z] for y in (0.045, 0.05, 0.055) for z in (0.045, 0.05, 0.055)])
    touch = LogOdds(free=-3.0, occupied=3.5)
    grid.integrate(pad, np.tile([1.0, 0, 0], (9, 1)), 0.035, False, model=touch)
    grid.mark_occupied(pad + [0.042, 0, 0], touch.occupied)
    assert _cell(grid, [0.02, 0.05, 0.05]) == pytest.approx(touch.free)
    assert _cell(grid, [0.0445, 0.05, 0.05]) == pytest.approx(touch.occupied)
    assert _cell(grid, [0.07, 0.05, 0.05]) == 0.0


def test_log_odds_are_clamped():
    grid = _grid()
    for _ in range(20):
        grid.integrate([[-0.2, 0.05, 0.05]], [[1.0, 0, 0]], [0.26], [True], model=CAMERA)
    assert grid.log_odds.max() == pytest.approx(grid.clamp) and grid.log_odds.min() == pytest.approx(-grid.clamp)


def test_bad_boxes_and_voxels_are_refused_by_name():
    with pytest.raises(PerceptionError, match="lo < hi"):
        OccupancyGrid([0, 0, 0], [0.1, 0.0, 0.1], 0.005)
    with pytest.raises(PerceptionError, match="voxel_m"):
        OccupancyGrid([0, 0, 0], [0.1, 0.1, 0.1], 0.0)


# -- information gain ---------------------------------------------------------------------

def _sweep(y: float):
    pad = np.array([[-0.01, y, z] for z in (0.045, 0.05, 0.055)])
    return sweep_bundle(pad, [1.0, 0.0, 0.0], 0.12)


def test_gain_is_higher_through_unseen_cells_than_through_seen_ones():
    grid = _grid()
    seen = np.array([[-0.01, 0.02, z] for z in (0.045, 0.05, 0.055)])
    grid.integrate(seen, np.tile([1.0, 0, 0], (3, 1)), 0.12, False, model=LogOdds(-3.5, 3.5))
    gains = expected_gains(grid, [_sweep(0.02), _sweep(0.08)])
    assert gains[1] > 3 * gains[0] > 0


def test_a_fully_known_grid_offers_no_gain():
    grid = _grid()
    grid.log_odds[:] = -grid.clamp
    grid.log_odds[5:10, 5:10, 5:10] = grid.clamp
    grid.clamp = 30.0
    grid.log_odds *= 8  # beyond float32 resolution of p: entropy 0 to within 1e-6 bits per cell
    K = np.array([[250.0, 0, 256], [0, 250.0, 256], [0, 0, 1]])
    from core.transforms import look_at
    view = view_bundle(grid, look_at([0.4, 0.05, 0.3], [0.05, 0.05, 0.05]), K, (512, 512), 3.0, 400)
    gains = expected_gains(grid, [view, _sweep(0.05)])
    assert len(view) > 100
    np.testing.assert_allclose(gains, 0.0, atol=0.05)


def test_an_occupied_surface_hides_what_lies_behind_it():
    grid = _grid()
    grid.log_odds[1, :, :] = grid.clamp  # a wall at x = 0.005..0.01
    open_gain = expected_gains(_grid(), [_sweep(0.05)])[0]
    walled_gain = expected_gains(grid, [_sweep(0.05)])[0]
    assert walled_gain < 0.3 * open_gain


def test_a_view_that_looks_away_from_the_grid_gains_nothing():
    grid = _grid()
    from core.transforms import look_at
    K = np.array([[250.0, 0, 256], [0, 250.0, 256], [0, 0, 1]])
    away = view_bundle(grid, look_at([0.5, 0.05, 0.05], [1.0, 0.05, 0.05]), K, (512, 512), 3.0, 400)
    towards = view_bundle(grid, look_at([0.5, 0.05, 0.05], [0.05, 0.05, 0.05]), K, (512, 512), 3.0, 400)
    gains = expected_gains(grid, [away, towards])
    assert gains[0] == 0.0 and gains[1] > 50
