"""Issue 13: a registration that knows when it is wrong (hypotheses, flag, covariance).

These fail on the code before issue 13 (``Registration`` had none of these fields,
and one-sided or sparse scenes came back as confident single answers).
"""

import numpy as np
import pytest

from core.transforms import apply, make_T
from perception import metrics
from perception.registration import register, touch_disagreement
from perception.registration.result import Hypothesis
from perception.registration.tiqf import TiqfConfig
from tests.perception.test_registration_shapes import blob_surface, random_pose


@pytest.fixture(scope="module")
def model():
    return blob_surface(1024, np.random.default_rng(500))


def _cap(n, rng, fraction=0.15):
    """n points from the top 15% of the surface along a random direction (one side)."""
    dense = blob_surface(20_000, rng)
    d = rng.normal(size=3)
    height = (dense - dense.mean(axis=0)) @ (d / np.linalg.norm(d))
    cap = dense[height >= np.quantile(height, 1.0 - fraction)]
    return cap[rng.choice(len(cap), n, replace=False)]


@pytest.mark.parametrize("seed", [0, 4, 5])
def test_one_sided_scene_is_flagged(model, seed):
    """Seed 4 came back wrong (ADD 0.49 diameters) with a single hypothesis: only the
    free-motion test catches it."""
    rng = np.random.default_rng(seed)
    T = random_pose(rng)
    result = register(model, apply(T, _cap(60, rng)), seed=seed)
    assert result.ambiguous, result.info
    assert result.ambiguity_reason


@pytest.mark.parametrize("n", [3, 5, 8])
def test_sparse_scene_is_flagged_as_too_few_points(model, n):
    rng = np.random.default_rng(n)
    T = random_pose(rng)
    result = register(model, apply(T, blob_surface(n, rng)), seed=n)
    assert result.ambiguous
    assert "too few points" in result.ambiguity_reason


def test_scale_needs_more_points_than_pose(model):
    rng = np.random.default_rng(14)
    T = random_pose(rng)
    scene = apply(T, blob_surface(14, rng))
    assert "too few points" not in register(model, scene, seed=1).ambiguity_reason
    assert "too few points" in register(model, scene, seed=1,
                                        estimate_scale=True).ambiguity_reason


def test_thin_strip_that_passes_the_collinearity_check_is_flagged(model):
    rng = np.random.default_rng(6)
    line = np.linspace(-1.0, 1.0, 9)[:, None] * np.array([[1.0, 0.2, 0.0]])
    strip = line + rng.normal(scale=[0.0, 0.01, 0.004], size=(9, 3))
    result = register(model, strip, seed=0)
    assert result.ambiguous
    assert "thin strip" in result.ambiguity_reason


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_surface_scene_is_correct_and_not_flagged(model, seed):
    rng = np.random.default_rng(seed)
    T = random_pose(rng)
    result = register(model, apply(T, blob_surface(120, rng)), seed=seed)
    assert metrics.add(result.T, T, model) < 0.02 * metrics.model_diameter(model)
    assert not result.ambiguous, result.ambiguity_reason


def test_hypotheses_are_distinct_scored_and_best_first(model):
    rng = np.random.default_rng(0)
    T = random_pose(rng)
    result = register(model, apply(T, _cap(60, rng)), seed=0)
    hyps = result.hypotheses
    assert len(hyps) >= 2
    np.testing.assert_array_equal(hyps[0].T, result.T)
    assert hyps[0].rotation_from_best_deg == 0.0 and hyps[0].translation_from_best == 0.0
    assert [h.cost for h in hyps[1:]] == sorted(h.cost for h in hyps[1:])
    assert all(0.0 <= h.inlier_ratio <= 1.0 for h in hyps)
    for h in hyps[1:]:  # distinct: each moves the model noticeably
        moved = np.linalg.norm(apply(h.T, model) - apply(result.T, model), axis=1)
        assert np.sqrt(np.mean(moved**2)) >= 0.05 * metrics.model_diameter(model)


def test_covariance_is_symmetric_and_shrinks_with_more_points(model):
    stds = []
    for n in (20, 200):
        rng = np.random.default_rng(n)
        result = register(model, apply(random_pose(rng), blob_surface(n, rng)), seed=1)
        cov = result.covariance
        for m in (cov.quaternion, cov.rotation, cov.translation):
            np.testing.assert_allclose(m, m.T, atol=1e-15)
            assert np.linalg.eigvalsh(m).min() > -1e-15
        stds.append(cov.rotation_std_deg.max())
    assert stds[1] < 0.5 * stds[0]


def test_rotation_about_a_strip_is_the_uncertain_one(model):
    """The filter sees how the matches spread: about the strip's own axis the
    rotation is barely pinned, and its covariance says so. An SVD solve has none."""
    axis = np.array([1.0, 0.0, 0.0])
    pts = np.array([p for p in blob_surface(20_000, np.random.default_rng(7))
                    if abs(p[1]) < 0.03 and p[2] > 0])  # a thin band over the top
    T = make_T(t=[0.5, -0.2, 1.0])
    result = register(model, apply(T, pts[::10]), seed=2)
    vals, vecs = np.linalg.eigh(result.covariance.rotation)
    assert abs(vecs[:, -1] @ axis) > 0.9
    assert vals[-1] > 10.0 * vals[-2]
    svd = register(model, apply(T, pts[::10]), seed=2,
                   filter_config=TiqfConfig(rotation_solver="svd"))
    assert svd.covariance is None


def test_touch_disagreement_prefers_the_line_where_hypotheses_differ(model):
    """Two hypotheses 40 deg apart about z: a line along z through the rotation
    axis sees the same contact under both, a line from the side does not."""
    turn = make_T(np.array([[np.cos(0.7), -np.sin(0.7), 0.0],
                            [np.sin(0.7), np.cos(0.7), 0.0], [0.0, 0.0, 1.0]]))
    hyps = [Hypothesis(np.eye(4), np.ones(3), 0.0, 1.0), Hypothesis(turn, np.ones(3), 0.0, 1.0)]
    origins = np.array([[0.0, 0.0, 3.0], [3.0, 0.4, 0.0]])
    directions = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    out = touch_disagreement(model, hyps, origins, directions)
    assert out.hit_fraction.tolist() == [1.0, 1.0]
    assert out.spread[0] < 0.05 and out.spread[1] > 0.1
    assert out.score[1] > 3 * out.score[0]
    miss = touch_disagreement(model, hyps, [[0.0, 5.0, 5.0]], [[0.0, 0.0, 1.0]])
    assert miss.hit_fraction[0] == 0.0 and miss.score[0] == 0.0
    assert np.isnan(miss.contacts).all()


def test_a_line_that_hits_under_one_hypothesis_only_scores_high(model):
    far = make_T(t=[10.0, 0.0, 0.0])
    hyps = [Hypothesis(np.eye(4), np.ones(3), 0.0, 1.0), Hypothesis(far, np.ones(3), 0.0, 1.0)]
    out = touch_disagreement(model, hyps, [[0.0, 0.0, 3.0]], [[0.0, 0.0, -1.0]])
    assert out.hit_fraction[0] == 0.5
    assert out.score[0] == pytest.approx(0.5 * metrics.model_diameter(model), rel=0.05)
