"""S-TIQF through the public entry point ``perception.registration.register``."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from core.errors import PerceptionError
from core.transforms import apply, invert
from perception import metrics
from perception.registration import Registration, register
from perception.registration.tiqf import TiqfConfig

from tests.perception.test_registration_shapes import blob_surface, posed_scene


@pytest.fixture(scope="module")
def model():
    return blob_surface(1024, np.random.default_rng(100))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_recovers_random_poses_from_an_independent_sparse_scene(model, seed):
    rng = np.random.default_rng(seed)
    scene, T_true = posed_scene(60, rng)
    result = register(model, scene, seed=seed)
    diameter = metrics.model_diameter(model)
    assert isinstance(result, Registration)
    assert metrics.add(result.T, T_true, model) < 0.02 * diameter
    assert metrics.rotation_error_deg(result.T, T_true) < 3.0
    assert result.converged
    assert result.cost < 0.1  # RMSE of scene-to-model distances, model units


@pytest.mark.parametrize("seed", [4, 5])
def test_exact_recovery_when_scene_points_are_model_points(model, seed):
    """Noise-free and with true counterparts, BBP matches are exact: so is the pose."""
    rng = np.random.default_rng(seed)
    scene_idx = rng.choice(len(model), 100, replace=False)
    _, T_true = posed_scene(3, rng)
    scene = apply(T_true, model[scene_idx])
    result = register(model, scene, seed=seed,
                      filter_config=TiqfConfig(surface_projection="none"))
    np.testing.assert_allclose(result.T, T_true, atol=1e-6)
    assert result.cost < 1e-6


def test_result_contract(model):
    scene, _ = posed_scene(30, np.random.default_rng(7))
    result = register(model, scene, seed=7)
    assert result.T.shape == (4, 4)
    np.testing.assert_allclose(result.T[:3, :3] @ result.T[:3, :3].T, np.eye(3), atol=1e-9)
    np.testing.assert_array_equal(result.scale, np.ones(3))
    assert result.iterations >= 1 and result.runtime_s > 0.0 and result.method == "stiqf"


def test_same_seed_same_answer(model):
    scene, _ = posed_scene(25, np.random.default_rng(8))
    a, b = register(model, scene, seed=3), register(model, scene, seed=3)
    np.testing.assert_array_equal(a.T, b.T)


def test_scale_recovery(model):
    rng = np.random.default_rng(9)
    errors = []
    for _ in range(3):
        s_true = rng.uniform(0.7, 1.3, size=3)
        scene, T_true = posed_scene(150, rng, scale=s_true)
        result = register(model, scene, estimate_scale=True, seed=1)
        errors.append(np.abs(result.scale / s_true - 1.0))
        assert metrics.adi(result.T, T_true, model, result.scale, s_true) < 0.05
    assert np.mean(errors) < 0.02
    assert np.max(errors) < 0.05


def test_not_converged_is_reported_with_a_meaningful_cost(model):
    scene, _ = posed_scene(40, np.random.default_rng(10))
    result = register(model, scene, seed=0, filter_config=TiqfConfig(max_iterations=1),
                      max_rounds=1)
    assert result.converged is False
    assert np.isfinite(result.cost) and result.cost > 0.0


@pytest.mark.parametrize("scene, match", [
    (np.zeros((2, 3)), "at least 3"),
    (np.array([[0.0, 0, 0], [1, 1, 1], [np.nan, 0, 0], [2, 0, 1]]), "NaN or inf"),
    (np.array([[0.0, 0, 0], [1, 1, 1], [np.inf, 0, 0], [2, 0, 1]]), "NaN or inf"),
    (np.outer(np.arange(10.0), [1.0, 2.0, 3.0]) + 0.5, "collinear"),
    (np.zeros((5, 2)), r"\(N, 3\)"),
])
def test_bad_scene_raises(model, scene, match):
    with pytest.raises(PerceptionError, match=match):
        register(model, scene)


@pytest.mark.parametrize("empty", [np.zeros((0, 3)), []])
def test_empty_model_raises(empty):
    with pytest.raises(PerceptionError, match="empty"):
        register(empty, np.random.default_rng(0).normal(size=(10, 3)))


def test_unknown_method_raises(model):
    with pytest.raises(PerceptionError, match="unknown registration method"):
        register(model, model[:10], method="magic")


def test_inverse_direction_is_consistent(model):
    """T maps model points into the scene frame: invert(T) takes the scene home."""
    scene, T_true = posed_scene(80, np.random.default_rng(11))
    result = register(model, scene, seed=0)
    back = apply(invert(result.T), scene)
    dist, _ = cKDTree(model).query(back)
    assert dist.mean() < 0.05  # model spacing is ~0.07 here
    wrong, _ = cKDTree(model).query(apply(result.T, scene))  # the other way round
    assert wrong.mean() > 1.0
