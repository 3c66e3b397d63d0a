"""SE(3) helpers: the robust mean, the jackknife spread and the Z F Y solve."""

import numpy as np

from calibration.se3 import exp_se3, jackknife_spread, pose_error, robust_se3_mean, solve_zfy


def _near(T, rng, m, deg):
    return T @ exp_se3(np.concatenate([rng.normal(0, np.radians(deg), 3), rng.normal(0, m, 3)]))


def test_robust_mean_rejects_the_outliers_and_averages_the_rest():
    rng = np.random.default_rng(0)
    T = exp_se3(np.array([0.1, -0.2, 0.3, 0.05, 0.02, -0.01]))
    poses = [_near(T, rng, 0.0005, 0.05) for _ in range(8)]
    poses[3] = T @ exp_se3(np.array([0, 0, np.radians(4), 0.02, 0, 0]))
    poses[6] = T @ exp_se3(np.array([np.radians(3), 0, 0, 0, -0.015, 0]))
    mean = robust_se3_mean(poses, k=3.0, floor_m=0.002, floor_deg=0.3)
    assert list(np.flatnonzero(~mean.inlier)) == [3, 6]
    err_m, err_deg = pose_error(mean.T, T)
    assert err_m < 0.0006 and err_deg < 0.06


def test_jackknife_spread_scales_with_the_scatter():
    rng = np.random.default_rng(1)
    T = np.eye(4)
    tight = jackknife_spread(T, [_near(T, rng, 0.0001, 0.01) for _ in range(6)])
    loose = jackknife_spread(T, [_near(T, rng, 0.001, 0.1) for _ in range(6)])
    assert loose[0] > 5 * tight[0] and loose[1] > 5 * tight[1]
    assert jackknife_spread(T, [T]) == (float("inf"), float("inf"))


def test_zfy_recovers_both_unknowns():
    rng = np.random.default_rng(2)
    Z, Y = exp_se3(np.array([0.0, 0.0, 1.2, 0.1, 0.6, 0.0])), exp_se3(np.array([0.1, 0.0, 0.05, 0.0, 0.06, 0.04]))
    F = [exp_se3(np.concatenate([rng.normal(0, 0.6, 3), rng.normal(0, 0.3, 3)])) for _ in range(8)]
    W = [Z @ Fi @ Y for Fi in F]
    Z_hat, Y_hat, rms = solve_zfy(W, F, _near(Z, rng, 0.01, 2), _near(Y, rng, 0.01, 2))
    assert pose_error(Z_hat, Z)[0] < 1e-6 and pose_error(Y_hat, Y)[1] < 1e-5 and rms < 1e-6
