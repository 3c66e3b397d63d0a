"""The table-plane extrinsic: the table seen from several tilted views pins the camera mount."""

import numpy as np

from calibration.se3 import exp_se3, pose_error
from calibration.table_plane import table_extrinsic
from core.transforms import apply, invert, look_at


def test_the_table_alone_recovers_the_mount_from_tilted_views():
    rng = np.random.default_rng(0)
    X_true = exp_se3(np.array([0.01, -0.02, 0.03, 0.002, 0.06, 0.045]))
    X0 = X_true @ exp_se3(np.array([0.05, -0.04, 0.06, 0.012, -0.01, 0.015]))  # ~5 deg, 2 cm off
    table = np.column_stack([rng.uniform(-0.5, 0.5, (4000, 2)), np.zeros(4000)])
    clouds, A = [], []
    for k, (az, el) in enumerate(((0.3, 40), (1.4, 65), (2.5, 50), (-0.8, 35), (-2.0, 70))):
        eye = 0.5 * np.array([np.cos(np.radians(el)) * np.cos(az), np.cos(np.radians(el)) * np.sin(az), np.sin(np.radians(el))])
        # rolled about the optical axis: views that all keep the camera's x level (look_at) leave the
        # mount's shift along that x unseen by the table (its up vector stays in the camera's y-z plane)
        T_wc = look_at(eye, rng.normal(0, 0.05, 3) * [1, 1, 0]) @ exp_se3(np.array([0, 0, 0.4 * (k - 2), 0, 0, 0]))
        clouds.append(apply(invert(T_wc), table))
        A.append(T_wc @ invert(X_true))
    X = table_extrinsic(clouds, A, X0, rng)
    assert pose_error(X0, X_true)[0] > 0.015
    err_m, err_deg = pose_error(X, X_true)
    assert err_m < 2e-3 and err_deg < 0.05, (err_m, err_deg)
