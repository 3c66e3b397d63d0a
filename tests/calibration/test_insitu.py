"""In situ calibration on synthetic data: exact recovery, outlier views, the leave-one-out spread, bad input."""

import numpy as np
import pytest

from calibration.insitu import calibrate_eye_in_hand, calibrate_eye_to_hand, calibrate_with_base
from calibration.se3 import exp_se3, pose_error
from config.calibration import CalibrationConfig
from core.transforms import apply, invert
from tests.calibration.synthetic import make_scene

CFG = CalibrationConfig()


def test_exact_recovery_on_noise_free_data():
    views, tactile, T_wb, X_true, X0 = make_scene(np.random.default_rng(1))
    result = calibrate_eye_in_hand(views, tactile, T_wb, X0, CFG)
    err_m, err_deg = pose_error(result.T, X_true)
    assert result.ok, result.problems
    # not zero: the local quadrics straddle the block's edges (the sim's objects are smooth)
    assert err_m < 3e-4 and err_deg < 0.03, (err_m, err_deg)
    assert pose_error(X0, X_true)[0] > 0.009  # it really started 1 cm away
    assert result.outliers == []
    assert all(v.residual_rms_mm < 1.0 for v in result.views)


def _with_view_2_moved(rng, shift_m: float, **scene):
    """The calibration of a scene whose view 2 reports its flange 3 deg and ``shift_m`` off; (result, truth)."""
    views, tactile, T_wb, X_true, X0 = make_scene(rng, **scene)
    views[2].T_base_flange = views[2].T_base_flange @ exp_se3(np.array([0.0, np.radians(3), 0.0, shift_m, 0.0, 0.0]))
    return calibrate_eye_in_hand(views, tactile, T_wb, X0, CFG), X_true


def test_a_view_with_a_wrong_flange_pose_is_flagged_and_left_out():
    result, X_true = _with_view_2_moved(np.random.default_rng(2), 0.01)
    assert result.outliers == [2]
    assert "residual" in " ".join(result.views[2].reasons)
    err_m, err_deg = pose_error(result.T, X_true)
    assert err_m < 5e-4 and err_deg < 0.05, (err_m, err_deg)


def test_a_view_so_far_off_that_few_contacts_reach_its_surface_is_flagged():
    """The benchmark's gross outlier (3 deg, 2 cm): its gate keeps a few points with a small residual."""
    result, X_true = _with_view_2_moved(np.random.default_rng(3), 0.02, depth_noise_m=0.0015)
    assert result.outliers == [2]
    assert "tactile points lie on its surface" in " ".join(result.views[2].reasons)
    err_m, err_deg = pose_error(result.T, X_true)
    assert err_m < 1e-3 and err_deg < 0.1, (err_m, err_deg)


def test_leave_one_out_spread_grows_with_noise():
    quiet = calibrate_eye_in_hand(*_args(make_scene(np.random.default_rng(3))), CFG)
    noisy = calibrate_eye_in_hand(*_args(make_scene(np.random.default_rng(3), depth_noise_m=0.0015)), CFG)
    assert 0 < quiet.loo_spread_mm < noisy.loo_spread_mm < CFG.accept_loo_m * 1000
    assert noisy.ok


def test_an_object_that_moved_between_views_is_refused():
    views, tactile, T_wb, X_true, X0 = make_scene(np.random.default_rng(4))
    moved = exp_se3(np.array([0.0, 0.0, np.radians(8), 0.015, 0.01, 0.0]))  # the object, in the world
    for v in views[3:]:
        T_world_camera = T_wb @ v.T_base_flange @ X_true
        v.points_camera = apply(invert(T_world_camera) @ moved @ T_world_camera, v.points_camera)
    result = calibrate_eye_in_hand(views, tactile, T_wb, X0, CFG)
    assert not result.ok
    assert any("moved" in p for p in result.problems), result.problems


@pytest.mark.parametrize("n_views,n_contacts,needle", [(2, 150, "views given"), (6, 20, "tactile contact points")])
def test_too_few_views_or_touches_keep_the_start(n_views, n_contacts, needle):
    views, tactile, T_wb, _, X0 = make_scene(np.random.default_rng(5), views=max(n_views, 3), contacts=n_contacts)
    result = calibrate_eye_in_hand(views[:n_views], tactile, T_wb, X0, CFG)
    assert not result.ok and np.array_equal(result.T, X0)
    assert any(needle in p for p in result.problems), result.problems


def test_static_camera_eye_to_hand():
    views, tactile, T_wb, X_true, _ = make_scene(np.random.default_rng(6), views=3)
    T_world_camera = [T_wb @ v.T_base_flange @ X_true for v in views]
    start = T_world_camera[0] @ exp_se3(np.array([0.01, 0.02, -0.01, 0.008, -0.005, 0.004]))
    # one static camera, three captures of the same view (a real camera would give new noise each time)
    result = calibrate_eye_to_hand([views[0].points_camera] * 3, tactile, start, CFG)
    err_m, err_deg = pose_error(result.T, T_world_camera[0])
    # one viewpoint leaves turning about the viewed point loose: well below the start, not exact
    assert pose_error(start, T_world_camera[0])[0] > 0.009
    assert err_m < 2e-3 and err_deg < 0.3, (err_m, err_deg)


def test_unknown_panda_base_is_estimated_too():
    views, tactile, T_wb, X_true, X0 = make_scene(np.random.default_rng(7), start_error=(0.005, 1.0))
    T_wb0 = T_wb @ exp_se3(np.array([0.0, 0.0, np.radians(1.0), 0.01, -0.005, 0.0]))
    result = calibrate_with_base(views, tactile, T_wb0, X0, CFG)
    assert pose_error(T_wb0, T_wb)[0] > 0.01
    base_m, base_deg = pose_error(result.T_world_base, T_wb)
    cam_m, cam_deg = pose_error(result.T, X_true)
    # the base is pinned less well than the camera (its rotation moves every view alike)
    assert base_m < 2e-3 and base_deg < 0.2 and cam_m < 1e-3 and cam_deg < 0.1, (base_m, base_deg, cam_m, cam_deg)


def _args(scene):
    views, tactile, T_wb, _, X0 = scene
    return views, tactile, T_wb, X0
