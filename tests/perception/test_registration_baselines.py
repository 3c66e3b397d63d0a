"""The baselines run through ``register`` and do what they are known to do."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.transforms import apply, make_T
from perception import metrics
from perception.registration import register
from perception.registration.baselines.sicp import shrink_lp
from tests.perception.test_registration_shapes import blob_surface, posed_scene


@pytest.fixture(scope="module")
def model():
    return blob_surface(1024, np.random.default_rng(200))


def _near_pose_scene(n, seed, degrees=15.0):
    """Scene close to the model's own pose: inside every local method's basin."""
    rng = np.random.default_rng(seed)
    R = Rotation.from_rotvec(rng.normal(size=3) / np.sqrt(3) * np.radians(degrees)).as_matrix()
    T = make_T(R, rng.normal(scale=0.05, size=3))
    return apply(T, blob_surface(n, rng)), T


@pytest.mark.parametrize("method", ["icp", "sicp", "cpd"])
def test_local_methods_converge_from_a_nearby_pose(model, method):
    scene, T_true = _near_pose_scene(120, 1)
    result = register(model, scene, method, seed=0)
    assert metrics.rotation_error_deg(result.T, T_true) < 3.0
    assert metrics.add(result.T, T_true, model) < 0.05


@pytest.mark.parametrize("method", ["icp", "cpd"])
def test_local_methods_fail_from_a_half_turn(model, method):
    """The reason for the global stage: a local method stays in the wrong basin."""
    rng = np.random.default_rng(2)
    T_true = make_T(Rotation.from_rotvec([0.0, np.pi * 0.95, 0.0]).as_matrix())
    scene = apply(T_true, blob_surface(120, rng))
    result = register(model, scene, method, seed=0)
    assert metrics.rotation_error_deg(result.T, T_true) > 30.0


def test_sa_icp_recovers_a_random_pose(model):
    scene, T_true = posed_scene(80, np.random.default_rng(3))
    result = register(model, scene, "sa_icp", seed=3)
    assert metrics.add(result.T, T_true, model) < 0.05 * metrics.model_diameter(model)


@pytest.mark.parametrize("method", ["ransac_fpfh", "fgr"])
def test_feature_methods_return_a_rigid_pose_on_a_dense_scene(model, method):
    rng = np.random.default_rng(4)
    scene, T_true = posed_scene(1024, rng)
    result = register(model, scene, method, seed=4)
    R = result.T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-6)
    assert np.isfinite(result.cost)
    if method == "ransac_fpfh":  # dense scenes are where FPFH works
        assert metrics.add(result.T, T_true, model) < 0.1 * metrics.model_diameter(model)


def test_cpd_estimates_an_isotropic_scale(model):
    scene, _ = _near_pose_scene(200, 5, degrees=5.0)
    result = register(model, scene * 1.2, "cpd", estimate_scale=True, seed=0)
    np.testing.assert_allclose(result.scale, 1.2, rtol=0.03)


def test_lp_shrinkage_is_the_proximal_step():
    p, mu = 0.4, 10.0
    h = np.array([[0.01, 0.0, 0.0], [0.0, 2.0, 0.0], [0.3, 0.4, 0.0]])
    z = shrink_lp(h, p, mu)
    np.testing.assert_array_equal(z[0], 0.0)  # small residuals are set to zero
    for k in (1, 2):
        a, norm_h = np.linalg.norm(z[k]), np.linalg.norm(h[k])
        np.testing.assert_allclose(z[k] / a, h[k] / norm_h)  # same direction
        assert a + (p / mu) * a ** (p - 1.0) == pytest.approx(norm_h, rel=1e-6)  # stationary
        # and better than zero for the proximal objective
        assert a**p + mu / 2 * (a - norm_h) ** 2 < mu / 2 * norm_h**2
