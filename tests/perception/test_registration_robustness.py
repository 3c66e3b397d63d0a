"""Issue 13's three robustness bugs: each test failed on the code before the fix."""

import numpy as np
import pytest

from core.errors import PerceptionError
from perception import metrics
from perception.registration import register
from perception.registration.tiqf import TiqfConfig
from tests.perception.test_registration_shapes import blob_surface, posed_scene


@pytest.fixture(scope="module")
def model():
    return blob_surface(1024, np.random.default_rng(400))


def test_zero_process_noise_runs_and_still_recovers_the_pose(model):
    """JPJ^T is singular along the quaternion itself; without process noise the next
    update inverted it and raised LinAlgError."""
    scene, T_true = posed_scene(60, np.random.default_rng(1))
    result = register(model, scene, seed=1, filter_config=TiqfConfig(process_std=0.0))
    assert metrics.add(result.T, T_true, model) < 0.02 * metrics.model_diameter(model)


def test_ransac_fpfh_repeats_with_the_same_seed(model):
    """register(seed=...) must seed Open3D's own generator, which RANSAC draws from."""
    scene, _ = posed_scene(300, np.random.default_rng(2))
    import open3d

    answers = []
    for disturb in (11, 12, 13):
        open3d.utility.random.seed(disturb)  # whatever state the caller left behind
        answers.append(register(model, scene, "ransac_fpfh", seed=5).T)
    for T in answers[1:]:
        np.testing.assert_array_equal(T, answers[0])


@pytest.mark.parametrize("bad", [
    [["a", "b", "c"], ["d", "e", "f"], ["g", "h", "i"]],
    np.array([[{}, 1, 2]] * 4, dtype=object),
    [[1.0, 2.0, 3.0], [1.0, 2.0], [0.0, 1.0, 2.0]],  # ragged
])
def test_non_numeric_scene_raises_a_perception_error(model, bad):
    with pytest.raises(PerceptionError, match="scene"):
        register(model, bad)


def test_non_numeric_model_raises_a_perception_error(model):
    with pytest.raises(PerceptionError, match="model"):
        register([["x", "y", "z"]] * 5, model[:20])
