"""The quaternion pseudo-measurement and its Kalman update (TIQF's core)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from core.transforms import matrix_to_quat, quat_to_matrix
from perception.registration import quaternion_filter as qf


def _random_pairs(seed, n=6):
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    a = rng.normal(size=(n, 3))
    return a, a @ R.T, matrix_to_quat(R)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_H_annihilates_the_true_quaternion(seed):
    a, b, x = _random_pairs(seed)
    H = qf.pseudo_measurement(a, b)
    assert H.shape == (6, 4, 4)
    assert np.abs(H @ x).max() < 1e-12


def test_H_with_the_sign_slip_does_not_annihilate_the_truth():
    """-[s]x instead of [s]x would fit the inverse rotation: pin the sign."""
    a, b, x = _random_pairs(3)
    s = b + a
    wrong = qf.pseudo_measurement(a, b)
    wrong[:, 1:, 1:] = -qf.skew(s)
    assert np.abs(wrong @ x).max() > 1e-2
    x_inv = x * np.array([1, -1, -1, -1])
    assert np.abs(wrong @ x_inv).max() < 1e-12


def test_H_block_layout_matches_the_reference():
    a, b = np.array([[1.0, 2.0, 3.0]]), np.array([[0.5, -1.0, 2.0]])
    d, s = b - a, b + a
    H = qf.pseudo_measurement(a, b)[0]
    np.testing.assert_allclose(H[0], np.r_[0.0, -d[0]])
    np.testing.assert_allclose(H[1:, 0], d[0])
    np.testing.assert_allclose(H[1:, 1:] @ np.array([1.0, 0.0, 0.0]), np.cross(s[0], [1, 0, 0]))


def test_all_pairs_information_equals_the_explicit_double_sum():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    w = rng.random(7) + 0.1
    explicit = np.zeros((4, 4))
    for i in range(7):
        for j in range(i + 1, 7):
            H = qf.pseudo_measurement(a[i] - a[j], b[i] - b[j])[0]
            explicit += w[i] * w[j] * H.T @ H
    np.testing.assert_allclose(qf.pair_information(a, b, w), explicit / w.sum(), atol=1e-10)


def test_update_moves_a_wrong_prior_to_the_truth_and_keeps_unit_norm():
    a, b, x_true = _random_pairs(11, n=30)
    prior = qf.QuaternionState(np.array([1.0, 0.0, 0.0, 0.0]), np.eye(4))
    info = qf.pair_information(a, b, np.ones(len(a)))
    state = prior
    for _ in range(3):
        state = qf.update(qf.QuaternionState(state.x, state.P + 0.01 * np.eye(4)), info, 1e-4)
    assert np.linalg.norm(state.x) == pytest.approx(1.0)
    assert abs(abs(state.x @ x_true) - 1.0) < 1e-9
    assert np.allclose(state.P, state.P.T)
    np.testing.assert_allclose(quat_to_matrix(state.x), quat_to_matrix(x_true), atol=1e-6)
