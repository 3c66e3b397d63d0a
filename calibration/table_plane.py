"""A coarse camera extrinsic from the table alone: every view sees the table top, the world's z = 0.

In view i the table is the plane ``n_i . p + d_i = 0`` (camera frame, ``support_plane``; n
towards the camera). Its world normal must be +z and the camera must stand ``d_i`` above it:
``R_Ai R_X n_i = e_z`` and ``u_i . t_X = d_i - t_Ai,z`` with ``u_i = R_Ai^T e_z`` (the world's up in
the flange frame of view i, ``A_i = T_world_flange``). The rotation is Wahba's problem over the
views (an SVD), the translation a linear least-squares, both with a weak pull towards the start (the
component along a direction every ``u_i`` is nearly orthogonal to is barely observed).
Views from several tilts *and rolls* pin all six degrees of freedom; views that all keep the
camera's x axis level (``look_at``, as the planned views do) leave the mount's shift along that
axis to the start, since the world's up then stays in every camera's y-z plane. Observed ones
come to a few millimetres (the depth's per-capture offset moves
each ``d_i``); that is enough to plan touches that land, and the
visuo-tactile fit then does the rest. Frames as ``insitu``: X = T_flange_camera.
"""

import numpy as np

from calibration.support_plane import support_plane
from core.transforms import make_T

PRIOR_WEIGHT = 0.005  # pull towards the start, against a unit weight per view (keeps an unobserved direction put)
PLANE_THRESHOLD_M = 0.004


def table_extrinsic(clouds_camera: list[np.ndarray], A: list[np.ndarray], X0: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
    """T_flange_camera from the table seen in each view (full camera-frame clouds) and the views' T_world_flange."""
    planes = [support_plane(c, PLANE_THRESHOLD_M, rng) for c in clouds_camera]
    ups = np.array([Ai[:3, :3].T @ [0.0, 0.0, 1.0] for Ai in A])
    normals = np.array([n for n, _ in planes])
    U, _, Vt = np.linalg.svd(ups.T @ normals + PRIOR_WEIGHT * X0[:3, :3])
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    b = np.array([d - Ai[2, 3] for (_, d), Ai in zip(planes, A)])
    M = np.vstack([ups, np.sqrt(PRIOR_WEIGHT) * np.eye(3)])
    rhs = np.concatenate([b, np.sqrt(PRIOR_WEIGHT) * X0[:3, 3]])
    t = np.linalg.lstsq(M, rhs, rcond=None)[0]
    return make_T(R, t)
