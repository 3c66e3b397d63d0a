"""Every UR model's kinematics against Universal Robots' published DH table (config/ur_models.py)."""

import numpy as np
import pytest

from config.ur_models import UR_MODELS
from planning.kinematics import load_ur5

ALPHA = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]


def dh_fk(arm, q):
    """Standard DH: T_i = Rz(q) Tz(d) Tx(a) Rx(alpha)."""
    d = [arm.d1, 0, 0, arm.d4, arm.d5, arm.d6]
    a = [0, arm.a2, arm.a3, 0, 0, 0]
    T = np.eye(4)
    for qi, di, ai, al in zip(q, d, a, ALPHA):
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        T = T @ np.array([[c, -s * ca, s * sa, ai * c], [s, c * ca, -c * sa, ai * s], [0, sa, ca, di], [0, 0, 0, 1]])
    return T


@pytest.mark.parametrize("name", sorted(UR_MODELS))
def test_each_models_kinematics_is_its_dh_table(name):
    arm, model = UR_MODELS[name], load_ur5(model=name)
    rng = np.random.default_rng(4)
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        np.testing.assert_allclose(model.fk(q), dh_fk(arm, q), atol=1e-12)


def test_the_shipped_urdf_is_the_cb3_ur5_and_the_ur5e_differs():
    q0 = np.zeros(6)
    # UR5 at zero: x = a2 + a3, y = -(d4 + d6), z = d1 - d5 (UR's CB-series table)
    np.testing.assert_allclose(load_ur5().fk(q0)[:3, 3], [-0.81725, -0.19145, -0.005491], atol=1e-9)
    np.testing.assert_allclose(load_ur5(model="ur5e").fk(q0)[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-9)


def test_series_rates():
    assert {n: m.max_rtde_hz for n, m in UR_MODELS.items()} == {"ur5": 125, "ur10": 125, "ur5e": 500, "ur10e": 500}
