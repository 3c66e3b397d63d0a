"""Linear tool moves: the poses along a straight line (position interpolated, orientation
slerped) and the joints that follow it by IK from the arm's own configuration.

One mechanism for the three places that need it: ``SafeArm``'s envelope checks a linear move
along these poses, and the simulated arms execute it along the same joints, so what is checked
is what moves (a real UR's moveL also stays on the branch it starts on).
"""

import math

import numpy as np

from core.transforms import make_T, matrix_to_quat, quat_to_matrix, rotation_angle
from planning.kinematics import RobotModel

LINE_SAMPLE_M, TURN_SAMPLE_RAD = 0.01, 0.02  # one pose per 10 mm or 0.02 rad, whichever is finer


def line_poses(T0: np.ndarray, T1: np.ndarray, *, min_samples: int = 1) -> list[np.ndarray]:
    """Tool poses from ``T0`` to ``T1`` (both included), at most 10 mm / 0.02 rad apart."""
    distance = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    turn = rotation_angle(T0[:3, :3].T @ T1[:3, :3])
    n = max(min_samples, math.ceil(distance / LINE_SAMPLE_M), math.ceil(turn / TURN_SAMPLE_RAD))
    q0, q1 = matrix_to_quat(T0[:3, :3]), matrix_to_quat(T1[:3, :3])
    return [make_T(quat_to_matrix(slerp(q0, q1, s)), T0[:3, 3] + s * (T1[:3, 3] - T0[:3, 3]))
            for s in np.linspace(0.0, 1.0, n + 1)]


def follow_line(model: RobotModel, q0, poses):
    """Joints along ``poses[1:]``, each solved from the previous (no random restarts).

    Yields ``(k, IKResult)`` per pose so the caller can check or stop at the first failure.
    """
    q = np.asarray(q0, float)
    for k, T in enumerate(poses[1:], 1):
        result = model.ik(T, q_seed=q, n_seeds=0)
        yield k, result
        if not result.success:
            return
        q = result.q


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions [w, x, y, z], the short way round."""
    d = float(np.dot(q0, q1))
    if d < 0.0:
        q1, d = -q1, -d
    if d > 0.9995:  # nearly equal: linear is exact enough and avoids dividing by ~0
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(d, 1.0))
    return (math.sin((1 - s) * theta) * q0 + math.sin(s * theta) * q1) / math.sin(theta)
