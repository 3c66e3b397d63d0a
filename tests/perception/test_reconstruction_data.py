"""The simulated training data and the input normalisation it shares with inference."""

import numpy as np
import pytest

from core.errors import PerceptionError
from core.transforms import make_T
from perception.reconstruction.canonical import normalise
from sim_fakes.reconstruction import data as rd
from sim_fakes.reconstruction.batches import TrainingStream


@pytest.fixture(scope="module")
def bottle():
    return rd.make_instance(0, "test", "bottle", 0)


def test_instances_repeat_for_a_seed_and_splits_never_share_one():
    a = rd.make_instance(3, "train", "cup", 1, samples=256)
    b = rd.make_instance(3, "train", "cup", 1, samples=256)
    np.testing.assert_array_equal(a.surface, b.surface)
    other = rd.make_instance(3, "bench", "cup", 1, samples=256)
    assert np.abs(np.ptp(other.surface, axis=0) - np.ptp(a.surface, axis=0)).max() > 1e-4


def test_a_view_sees_one_side_one_point_per_pixel(bottle):
    toward = np.array([1.0, 0.0, 0.0])
    idx = rd.visible(bottle.surface, bottle.normals, toward)
    seen = bottle.surface[idx]
    assert 200 < len(idx) < len(bottle.surface) / 3
    assert (bottle.normals[idx] @ toward > rd.GRAZING_COS).all()
    assert np.mean(seen[:, 0] > bottle.surface[:, 0].mean()) > 0.95  # the near half only
    assert len(np.unique(idx)) == len(idx)


def test_a_touch_is_a_small_patch_above_the_table(bottle):
    rng = np.random.default_rng(1)
    patch = rd.touch_patch(bottle, np.array([0.0, 1.0, 0.3]), rng)
    assert 1 <= len(patch) <= rd.TOUCH_POINTS
    assert np.ptp(patch, axis=0).max() < 2 * rd.TOUCH_RADIUS_M + 0.005
    assert patch[:, 2].min() > rd.TABLE_CLEARANCE_M - 0.004  # noise of 1 mm at most 4 sigma


def test_budgets_shape_the_observation(bottle):
    rng = np.random.default_rng(2)
    vt = rd.sample(bottle, rd.VISUO_TACTILE, rng)
    touch = rd.sample(bottle, rd.TOUCH_ONLY, rng)
    assert len(vt.input_world) > 3 * len(touch.input_world) > 0
    assert len(touch.input_world) <= 20 * rd.TOUCH_POINTS
    # the world pose is upright: heights survive it
    assert vt.truth_world[:, 2].min() == pytest.approx(0.0, abs=0.005)


def test_the_batch_stream_is_deterministic_and_normalised():
    a = TrainingStream(("cup", "mug"), seed=5, pool_size=2, batch_size=3, input_points=32)
    b = TrainingStream(("cup", "mug"), seed=5, pool_size=2, batch_size=3, input_points=32)
    x, y = a(7), b(7)
    np.testing.assert_array_equal(x.inputs, y.inputs)
    np.testing.assert_array_equal(x.targets, y.targets)
    assert x.inputs.shape == (3, 32, 3) and x.targets.shape == (3, rd.TARGET_POINTS, 3)
    assert not np.array_equal(a(8).inputs, x.inputs)
    # inputs are centred and of unit RMS radius (before resampling repeats points)
    assert np.abs(x.inputs.mean(axis=1)).max() < 0.5
    old = a.pool["cup"][0]
    a.new_epoch(1)  # refresh (16) is capped by the pool size (2): both cups replaced
    assert a._next_index["cup"] == 4 and a.pool["cup"][0] is not old


def test_normalise_centres_scales_and_maps_back():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(100, 3)) * [0.03, 0.05, 0.1] + [0.4, -0.2, 0.1]
    c, s = np.cos(0.7), np.sin(0.7)
    guess = make_T(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), [1.0, 2.0, 3.0])
    for T in (None, guess):
        local, norm = normalise(pts, T)
        np.testing.assert_allclose(local.mean(axis=0), 0.0, atol=1e-12)
        assert np.sqrt((local ** 2).sum(axis=1).mean()) == pytest.approx(1.0)
        np.testing.assert_allclose(norm.to_world(local), pts, atol=1e-12)
        np.testing.assert_allclose(norm.from_world(pts), local, atol=1e-12)
    # with a guess the frame turns with it: the local x axis is the guess's
    local, norm = normalise(pts, guess)
    np.testing.assert_allclose(norm.T_world_canonical[:3, :3], guess[:3, :3])


@pytest.mark.parametrize("points, field", [
    (np.zeros((10, 2)), "shape"),
    (np.full((10, 3), np.nan), "NaN"),
    (np.zeros((2, 3)), "at least"),
    (np.ones((10, 3)), "spread"),
])
def test_normalise_refuses_bad_input_naming_it(points, field):
    with pytest.raises(PerceptionError, match=field):
        normalise(points)


def test_normalise_refuses_an_improper_guess():
    with pytest.raises(PerceptionError, match="T_world_guess"):
        normalise(np.random.default_rng(0).normal(size=(10, 3)), np.diag([1.0, 1, -1, 1]))
