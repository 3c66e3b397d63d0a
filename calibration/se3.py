"""SE(3) helpers of the calibrations: small motions, pose errors, a robust mean, and
the robot-world / hand-eye solve ``W_i ~= Z @ F_i @ Y``.

Poses are 4x4 ``T_a_b``; small motions ``xi = (omega, v)`` (rad, m) act on the right,
``T @ exp(xi)``, so they live in the frame ``b``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core.transforms import invert, make_T, rotation_angle


def exp_se3(xi: np.ndarray) -> np.ndarray:
    """4x4 of a small motion ``(omega, v)``; rotation and translation applied separately (a
    first-order retraction: exact enough for the sub-degree steps of a refinement)."""
    xi = np.asarray(xi, float)
    return make_T(Rotation.from_rotvec(xi[:3]).as_matrix(), xi[3:])


def log_se3(T: np.ndarray) -> np.ndarray:
    """``(omega, v)`` with ``exp_se3(log_se3(T)) == T``."""
    return np.concatenate([Rotation.from_matrix(T[:3, :3]).as_rotvec(), T[:3, 3]])


def pose_error(T_estimate: np.ndarray, T_truth: np.ndarray) -> tuple[float, float]:
    """(translation error m, rotation error deg) between two poses of the same frame."""
    trans = float(np.linalg.norm(T_estimate[:3, 3] - T_truth[:3, 3]))
    return trans, float(np.degrees(rotation_angle(T_estimate[:3, :3].T @ T_truth[:3, :3])))


def se3_mean(poses: list[np.ndarray], weights=None) -> np.ndarray:
    """Weighted chordal mean: the rotation nearest (Frobenius) to the weighted sum of the
    rotations, the weighted mean of the translations."""
    w = np.ones(len(poses)) if weights is None else np.asarray(weights, float)
    M = sum(wi * T[:3, :3] for wi, T in zip(w, poses))
    U, _, Vt = np.linalg.svd(M)
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    t = np.sum([wi * T[:3, 3] for wi, T in zip(w, poses)], axis=0) / w.sum()
    return make_T(R, t)


@dataclass
class RobustMean:
    """The mean of the inliers; each pose's distance to it (m, deg) and whether it is one."""

    T: np.ndarray
    inlier: np.ndarray  # (n,) bool
    distance_m: np.ndarray
    distance_deg: np.ndarray
    threshold_m: float
    threshold_deg: float


def robust_se3_mean(poses: list[np.ndarray], *, k: float, floor_m: float, floor_deg: float,
                    rounds: int = 3) -> RobustMean:
    """SE(3) mean that rejects outliers: start at the medoid, keep the poses within
    ``max(floor, k * 1.4826 * MAD)`` in translation and rotation, average, repeat."""
    dist = np.array([[sum(x / f for x, f in zip(pose_error(a, b), (floor_m, floor_deg))) for b in poses]
                     for a in poses])
    centre = poses[int(np.argmin(dist.sum(axis=1)))]
    for _ in range(rounds):
        dm, dd = np.array([pose_error(T, centre) for T in poses]).T
        thr_m = max(floor_m, k * 1.4826 * float(np.median(dm)))
        thr_deg = max(floor_deg, k * 1.4826 * float(np.median(dd)))
        inlier = (dm <= thr_m) & (dd <= thr_deg)
        if not inlier.any():
            inlier = dm + dd == (dm + dd).min()
        centre = se3_mean([T for T, ok in zip(poses, inlier) if ok])
    dm, dd = np.array([pose_error(T, centre) for T in poses]).T
    return RobustMean(centre, inlier, dm, dd, thr_m, thr_deg)


def jackknife_spread(full: np.ndarray, leave_one_out: list[np.ndarray]) -> tuple[float, float]:
    """Jackknife standard error (m, deg) of an estimate from its leave-one-out estimates."""
    n = len(leave_one_out)
    if n < 2:
        return float("inf"), float("inf")
    d = np.array([log_se3(invert(full) @ T) for T in leave_one_out])
    var = (n - 1) / n * np.sum((d - d.mean(axis=0)) ** 2, axis=0)
    return float(np.sqrt(var[3:].sum())), float(np.degrees(np.sqrt(var[:3].sum())))


def solve_zfy(W: list[np.ndarray], F: list[np.ndarray], Z0: np.ndarray, Y0: np.ndarray,
              rot_weight_m: float = 0.1) -> tuple[np.ndarray, np.ndarray, float]:
    """Least squares ``W_i ~= Z @ F_i @ Y`` for unknown Z and Y from starts Z0, Y0.

    Robot-world and hand-eye at once (the Panda's base in the world and the camera on
    its flange, or a tracker frame and a marker on a tool). Rotation residuals are
    weighted as ``rot_weight_m`` metres per radian. Returns (Z, Y, RMS residual)."""
    def unpack(x):
        return Z0 @ exp_se3(x[:6]), Y0 @ exp_se3(x[6:])

    def residuals(x):
        Z, Y = unpack(x)
        out = []
        for Wi, Fi in zip(W, F):
            e = log_se3(invert(Wi) @ Z @ Fi @ Y)
            out.append(np.concatenate([e[:3] * rot_weight_m, e[3:]]))
        return np.concatenate(out)

    fit = least_squares(residuals, np.zeros(12), method="lm", xtol=1e-12, ftol=1e-12)
    Z, Y = unpack(fit.x)
    return Z, Y, float(np.sqrt(np.mean(fit.fun ** 2)))
