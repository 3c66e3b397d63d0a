"""Synthetic in situ calibration data: an L-shaped block (two boxes) seen from several flange
poses, touched at random surface points. World frame, metres; no simulator involved."""

import numpy as np

from calibration.insitu import CalibrationView
from calibration.se3 import exp_se3
from core.transforms import apply, invert, look_at

BOXES = (((0.0, 0.0, 0.06), (0.10, 0.06, 0.12)), ((0.06, 0.03, 0.03), (0.06, 0.10, 0.06)))  # (centre, size)


def block_surface(n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """(points, outward normals) uniformly on the faces of both boxes, minus the faces they share."""
    pts, nrm = [], []
    for centre, size in BOXES:
        c, s = np.asarray(centre), np.asarray(size)
        areas = np.array([s[1] * s[2], s[1] * s[2], s[0] * s[2], s[0] * s[2], s[0] * s[1], s[0] * s[1]])
        faces = rng.choice(6, size=n // 2, p=areas / areas.sum())
        u = rng.uniform(-0.5, 0.5, (n // 2, 3)) * s
        axis, sign = faces // 2, np.where(faces % 2 == 0, 1.0, -1.0)
        u[np.arange(len(u)), axis] = sign * s[axis] / 2
        normal = np.zeros((len(u), 3))
        normal[np.arange(len(u)), axis] = sign
        pts.append(c + u)
        nrm.append(normal)
    p, n_ = np.vstack(pts), np.vstack(nrm)
    inside_other = np.zeros(len(p), bool)
    for centre, size in BOXES:  # drop points buried in the other box
        inside_other |= np.all(np.abs(p - centre) < np.asarray(size) / 2 - 1e-9, axis=1)
    keep = ~inside_other & (p[:, 2] > 1e-6)  # the bottom rests on the table
    return p[keep], n_[keep]


def make_scene(rng, *, views: int = 6, contacts: int = 150, depth_noise_m: float = 0.0,
               start_error=(0.01, 2.0)):
    """(views, tactile world cloud, T_world_base, X_true, X_start)."""
    T_world_base = exp_se3(np.array([0, 0, -np.pi / 2, 0.0, 0.6, 0.0]))
    X_true = exp_se3(np.array([0.01, -0.02, 0.03, 0.0, 0.06, 0.045]))
    axis, shift = rng.normal(size=3), rng.normal(size=3)
    X_start = X_true @ exp_se3(np.concatenate([axis / np.linalg.norm(axis) * np.radians(start_error[1]),
                                               shift / np.linalg.norm(shift) * start_error[0]]))
    pts, nrm = block_surface(30000, rng)
    out = []
    for k in range(views):
        az = -np.pi / 2 + np.pi * (k + 0.5) / views - 0.4
        el = np.radians(35 + 35 * (k % 2))
        r = 0.42 + 0.1 * (k % 3)
        eye = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)]) * r + [0.03, 0.02, 0.06]
        T_world_camera = look_at(eye, np.array([0.03, 0.02, 0.06]) + rng.normal(0, 0.03, 3))
        T_base_flange = invert(T_world_base) @ T_world_camera @ invert(X_true)
        seen = np.einsum("ij,ij->i", nrm, eye - pts) > 0
        cam = apply(invert(T_world_camera), pts[seen])
        cam += rng.normal(0, depth_noise_m, cam.shape) * (cam / np.linalg.norm(cam, axis=1)[:, None])
        out.append(CalibrationView(cam, T_base_flange))
    tactile = pts[rng.choice(len(pts), contacts, replace=False)]
    return out, tactile, T_world_base, X_true, X_start
