"""Linear quaternion pseudo-measurements and their Kalman update (the core of TIQF).

For two correspondences (p_i, q_i), (p_j, q_j) with model vectors a = p_i - p_j and
scene vectors b = q_i - q_j, a rigid motion gives b = R a whatever the translation.
With the Hamilton quaternion x = [w, v] (scalar first) of R, ``x (x) [0,a] =
[0,b] (x) x`` rearranges to the linear constraint ``0 = H x`` with

    H = [[0, -d^T], [d, [s]x]],   d = b - a,   s = b + a.

(Writing -[s]x instead estimates the inverse rotation; the tests pin the sign.)
The filter treats ``z = 0 = H x + noise`` as a measurement of the state x and
runs the update in information form, which needs only 4x4 matrices however many
pairs there are.
"""

from dataclasses import dataclass

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """(...,3,3) cross-product matrices: ``skew(v) @ u == cross(v, u)``."""
    v = np.asarray(v, float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def pseudo_measurement(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,4,4) matrices H with ``H @ x == 0`` when ``b = R(x) a`` for each row of a, b."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    d, s = b - a, b + a
    H = np.zeros((len(a), 4, 4))
    H[:, 0, 1:] = -d
    H[:, 1:, 0] = d
    H[:, 1:, 1:] = skew(s)
    return H


def pair_information(a: np.ndarray, b: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """4x4 information ``sum_pairs w_i w_j H_ij^T H_ij / W`` over all pairs i<j.

    The sum over all pairs of correspondences equals W times the weighted sum over
    centroid-relative vectors (the pair differences are a quadratic form in the
    points), so all O(N^2) pairs cost O(N). Dividing by W = sum(w) counts each
    correspondence once instead of N-1 times, so the filter is not overconfident.
    """
    w = weights / weights.sum()
    a_c = a - w @ a
    b_c = b - w @ b
    H = pseudo_measurement(a_c, b_c)
    return np.einsum("k,kij,kil->jl", weights, H, H)


RADIAL_VARIANCE_SHARE = 1e-6  # radial variance put back after renormalising, relative to
                              # the mean tangent variance: small enough to change nothing
                              # when process noise is added (it dwarfs it), large enough
                              # that P stays invertible (condition ~1e6) when it is not


@dataclass
class QuaternionState:
    """Filter state: unit quaternion ``x`` [w,x,y,z] and its 4x4 covariance ``P``."""

    x: np.ndarray
    P: np.ndarray


def update(state: QuaternionState, information: np.ndarray,
           measurement_var: float) -> QuaternionState:
    """Kalman update with z = 0 in information form, then renormalisation.

    ``information`` is ``sum H^T H`` (unit noise); ``measurement_var`` is the
    pseudo-measurement noise variance. With z = 0 the posterior mean is
    ``P+ P^-1 x``, which shrinks towards 0 the more the pairs disagree with x.
    Renormalisation maps it back onto the unit sphere, x / |x|, and carries the
    covariance through the same map, P <- J P J^T with J = (I - u u^T) / |x| and
    u = x / |x|: the spread scales with 1/|x| and loses its radial part, which
    means nothing for a unit quaternion. That leaves P singular; a radial variance
    of ``RADIAL_VARIANCE_SHARE`` times the tangent spread is put back, so the next
    update can invert it even without process noise (``process_std=0``).
    """
    prior_info = np.linalg.inv(state.P)
    P = np.linalg.inv(prior_info + information / measurement_var)
    x = P @ (prior_info @ state.x)
    norm = float(np.linalg.norm(x))
    if not np.isfinite(norm) or norm < 1e-150:
        return state  # numerically void update: keep the prior rather than NaN
    u = x / norm
    J = (np.eye(4) - np.outer(u, u)) / norm
    P = J @ P @ J.T
    P += RADIAL_VARIANCE_SHARE * max(float(np.trace(P)) / 3.0, 1e-300) * np.outer(u, u)
    if u[0] < 0.0:  # keep the w >= 0 hemisphere so successive states compare
        u = -u
    return QuaternionState(u, 0.5 * (P + P.T))
