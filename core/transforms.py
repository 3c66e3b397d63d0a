"""Rigid transforms as 4x4 float64 matrices named ``T_a_b`` (pose of b in a).

Quaternions are Hamilton, scalar first ``[w, x, y, z]``; scipy uses scalar last,
so conversions happen here and nowhere else.
"""

import numpy as np


def _rotation():
    # scipy is imported on first use: camera worker processes start without it (~0.35 s).
    from scipy.spatial.transform import Rotation

    return Rotation


def make_T(R: np.ndarray | None = None, t: np.ndarray | None = None) -> np.ndarray:
    """4x4 homogeneous transform from a 3x3 rotation and a translation (m)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, without a general matrix inverse."""
    R, t = T[:3, :3], T[:3, 3]
    return make_T(R.T, -R.T @ t)


def apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (N,3) points from frame b to frame a with ``T_a_b``."""
    return points @ T[:3, :3].T + T[:3, 3]


def rotate(T: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate (N,3) direction vectors (normals, forces) from frame b to frame a."""
    return vectors @ T[:3, :3].T


def from_xyz_rpy(xyz, rpy) -> np.ndarray:
    """Transform from a position (m) and roll-pitch-yaw (rad, fixed axes x-y-z)."""
    return make_T(_rotation().from_euler("xyz", rpy).as_matrix(), np.asarray(xyz, float))


def to_xyz_rpy(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and roll-pitch-yaw (rad) of a transform."""
    return T[:3, 3].copy(), _rotation().from_matrix(T[:3, :3]).as_euler("xyz")


def quat_to_matrix(q_wxyz) -> np.ndarray:
    """3x3 rotation from a Hamilton quaternion ``[w, x, y, z]``."""
    w, x, y, z = q_wxyz
    return _rotation().from_quat([x, y, z, w]).as_matrix()


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Hamilton quaternion ``[w, x, y, z]`` with w >= 0 from a 3x3 rotation."""
    x, y, z, w = _rotation().from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def rotvec_to_T(pose6) -> np.ndarray:
    """UR pose ``[x, y, z, rx, ry, rz]`` (m, rotation vector in rad) to a 4x4."""
    pose6 = np.asarray(pose6, float)
    return make_T(_rotation().from_rotvec(pose6[3:]).as_matrix(), pose6[:3])


def T_to_rotvec(T: np.ndarray) -> np.ndarray:
    """4x4 to a UR pose ``[x, y, z, rx, ry, rz]``."""
    return np.concatenate([T[:3, 3], _rotation().from_matrix(T[:3, :3]).as_rotvec()])


def rotation_angle(R: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, robust near 0 and pi."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Pose of a camera at ``eye`` whose +z looks at ``target``; +y points roughly down.

    Optical convention (x right, y down, z forward), as the camera frame uses.
    """
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along up: any x will do
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_T(np.column_stack([x, y, z]), eye)
