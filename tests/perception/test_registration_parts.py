"""Building blocks of S-TIQF: distance field, annealing, correspondences, scale."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from perception import metrics
from perception.registration.annealing import anneal
from perception.registration.correspondences import (ModelIndex, best_buddies,
                                                     project_to_mls_surface)
from perception.registration.distance_field import DistanceField
from perception.registration.scale import isotropic_scale_guess, scale_step
from tests.perception.test_registration_shapes import blob_surface, posed_scene


@pytest.fixture(scope="module")
def model():
    return blob_surface(1024, np.random.default_rng(300))


def test_distance_field_tracks_the_kd_tree_within_a_cell(model):
    tree = cKDTree(model)
    field = DistanceField.build(tree)
    probes = np.random.default_rng(1).uniform(-1.0, 1.0, size=(500, 3))
    exact, _ = tree.query(probes)
    near = exact < 3 * field.cell  # the field is capped far away
    assert np.abs(field(probes)[near] - exact[near]).max() < field.cell
    far = np.array([[10.0, 0.0, 0.0]])
    assert field(far)[0] > 8.0  # outside the grid the box distance is added


def test_annealing_lands_in_the_right_basin(model):
    scene, T_true = posed_scene(60, np.random.default_rng(2))
    result = anneal(cKDTree(model), scene, np.random.default_rng(0),
                    scale_init=np.ones(3), estimate_scale=False)
    assert metrics.rotation_error_deg(result.T, T_true) < 25.0
    assert result.cost < 0.15
    costs = [c.cost for c in result.candidates]
    assert costs == sorted(costs)


def test_best_buddies_are_mutual_and_reject_the_far_outlier(model):
    index = ModelIndex.build(model)
    scene = np.vstack([model[:50] + 1e-4, [[5.0, 5.0, 5.0]]])
    pairs = best_buddies(scene, index)
    assert 50 not in pairs.scene_idx or pairs.distances.max() > 1.0
    np.testing.assert_array_equal(pairs.model_idx[pairs.scene_idx < 50],
                                  np.arange(50)[np.isin(np.arange(50), pairs.scene_idx)])
    for s, m in zip(pairs.scene_idx, pairs.model_idx):
        assert np.argmin(np.linalg.norm(scene - model[m], axis=1)) == s


def test_mls_feet_lie_closer_to_the_true_surface_than_model_vertices(model):
    rng = np.random.default_rng(3)
    truth = blob_surface(4000, rng)  # a dense stand-in for the continuous surface
    scene = blob_surface(200, rng)
    index = ModelIndex.build(model)
    pairs = best_buddies(scene, index)
    feet = project_to_mls_surface(pairs, scene, index)
    vertex_err = np.linalg.norm(scene[pairs.scene_idx] - pairs.model_points, axis=1).mean()
    foot_err = np.linalg.norm(scene[feet.scene_idx] - feet.model_points, axis=1).mean()
    assert foot_err < 0.5 * vertex_err
    dist_to_truth, _ = cKDTree(truth).query(feet.model_points)
    assert dist_to_truth.mean() < 0.03


def test_scale_step_moves_towards_the_true_scale():
    rng = np.random.default_rng(4)
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    feet = normals * 1.0  # points of a unit sphere, outward normals
    s_true = np.array([1.05, 0.97, 1.02])
    scene_unscaled = feet * s_true  # seen at scale 1, the scene sits off the surface
    s = scale_step(scene_unscaled, feet, normals, np.ones(3))
    assert np.all(np.abs(s - s_true) < np.abs(1.0 - s_true))


def test_isotropic_scale_guess():
    pts = blob_surface(2000, np.random.default_rng(5))
    assert isotropic_scale_guess(pts, 1.5 * pts + 3.0) == pytest.approx(1.5)
