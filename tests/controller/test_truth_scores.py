"""The simulated estimate's scores against the true surface (report and pipeline benchmark only)."""

import numpy as np

from controller.assembly.truth import surface_scores


def cylinder(n, radius=0.04, height=0.12, seed=0):
    rng = np.random.default_rng(seed)
    a, z = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, height, n)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), z])


def test_an_estimate_on_the_surface_succeeds_and_one_twice_too_wide_fails_the_stricter_rule():
    truth = cylinder(4000)
    diameter = float(np.linalg.norm(np.ptp(truth, axis=0)))
    good = surface_scores(cylinder(2000, seed=1), truth, diameter)
    assert good["add_m"] < 0.003 and good["success"] and good["success_adi"]
    assert good["scale_error_max"] < 0.05
    wide = cylinder(2000, seed=1) * [2.0, 2.0, 1.0]  # covers the truth from outside, twice its width
    scores = surface_scores(wide, truth, diameter)
    assert np.allclose(scores["scale_error"], [1.0, 1.0, 0.0], atol=0.05) and scores["scale_error_max"] > 0.9
    assert not scores["success"] and not scores["success_adi"]


def test_extra_estimated_surface_counts_in_adi_only():
    truth = cylinder(4000)
    diameter = float(np.linalg.norm(np.ptp(truth, axis=0)))
    extra = cylinder(2000, seed=1) + [0.0, 0.0, 0.2]  # a phantom second object above the target
    scores = surface_scores(np.vstack([cylinder(2000, seed=1), extra]), truth, diameter)
    assert scores["add_m"] < 0.003 and scores["adi_m"] > 0.1 * diameter
    assert scores["success"] and not scores["success_adi"]  # ADD (the rule) is the lenient one


def test_an_estimate_beside_the_target_fails_both_rules():
    truth = cylinder(4000)
    diameter = float(np.linalg.norm(np.ptp(truth, axis=0)))
    scores = surface_scores(cylinder(2000, seed=1) + [0.05, 0.0, 0.0], truth, diameter)
    assert not scores["success"] and not scores["success_adi"] and scores["add_m"] > 0.1 * diameter
