"""Pose and shape metrics."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.transforms import make_T
from perception import metrics


@pytest.fixture
def cloud():
    return np.random.default_rng(0).normal(size=(200, 3))


def test_identical_poses_score_zero(cloud):
    T = make_T(Rotation.random(random_state=1).as_matrix(), [1.0, 2.0, 3.0])
    assert metrics.add(T, T, cloud) == 0.0
    assert metrics.adi(T, T, cloud) == 0.0
    assert metrics.rotation_error_deg(T, T) == pytest.approx(0.0, abs=1e-5)
    assert metrics.translation_error(T, T) == 0.0


def test_pure_translation_offset(cloud):
    T = make_T(t=[0.3, 0.0, 0.4])
    assert metrics.add(T, np.eye(4), cloud) == pytest.approx(0.5)
    assert metrics.translation_error(T, np.eye(4)) == pytest.approx(0.5)
    assert metrics.rotation_error_deg(T, np.eye(4)) == pytest.approx(0.0, abs=1e-5)


def test_rotation_error_in_degrees():
    T = make_T(Rotation.from_euler("z", 30, degrees=True).as_matrix())
    assert metrics.rotation_error_deg(T, np.eye(4)) == pytest.approx(30.0)


def test_adi_forgives_a_symmetry_that_add_punishes():
    ring = np.array([[np.cos(t), np.sin(t), 0.0] for t in np.linspace(0, 2 * np.pi, 360, False)])
    T = make_T(Rotation.from_euler("z", 90, degrees=True).as_matrix())
    assert metrics.add(T, np.eye(4), ring) == pytest.approx(np.sqrt(2.0), rel=1e-6)
    assert metrics.adi(T, np.eye(4), ring) < 1e-9


def test_scale_enters_add(cloud):
    assert metrics.add(np.eye(4), np.eye(4), cloud, [1.1, 1, 1], [1, 1, 1]) > 0.0
    assert metrics.add(np.eye(4), np.eye(4), cloud, [1.1, 1, 1], [1.1, 1, 1]) == 0.0


def test_diameter_and_success():
    pts = np.array([[0.0, 0, 0], [3.0, 4.0, 0], [1.0, 1.0, 0]])
    assert metrics.model_diameter(pts) == pytest.approx(5.0)
    assert metrics.is_success(0.49, 5.0) and not metrics.is_success(0.5, 5.0)


def test_chamfer_distance(cloud):
    assert metrics.chamfer_distance(cloud, cloud) == 0.0
    assert metrics.chamfer_distance(cloud, cloud + [0.0, 0.0, 0.1]) == pytest.approx(0.2, rel=0.2)
