"""Printed patterns on simulated objects: a grey image on one flat face.

A ``PlanarTexture`` covers the object's top face (object frame z = ``z_m``, the face's
outward normal +z) centred on the object's axis: image column u grows with object x,
image row v with -y, so the pattern reads upright when seen from above with +y up.
The camera samples it bilinearly at its rays' hit points (``sample``).
"""

from dataclasses import dataclass

import numpy as np

from core.transforms import apply, invert

TOP_FACE_COS = 0.9  # a hit whose normal is within ~25 deg of the face's is on the face


@dataclass(frozen=True)
class PlanarTexture:
    """``image`` (H, W) uint8 grey over ``width_m`` x ``height_m`` (object x, y) at object z = ``z_m``."""

    image: np.ndarray
    width_m: float
    height_m: float
    z_m: float

    def sample(self, T_world_object: np.ndarray, points_world: np.ndarray, normals_world: np.ndarray) -> np.ndarray:
        """(N,) grey level in [0, 1] at the points, NaN where a point is off the textured face."""
        local = apply(invert(T_world_object), points_world)
        on_face = (normals_world @ T_world_object[:3, 2] > TOP_FACE_COS) & (np.abs(local[:, 2] - self.z_m) < 1e-3)
        h, w = self.image.shape
        u = (local[:, 0] / self.width_m + 0.5) * w - 0.5
        v = (0.5 - local[:, 1] / self.height_m) * h - 0.5
        inside = on_face & (u >= -0.5) & (u <= w - 0.5) & (v >= -0.5) & (v <= h - 0.5)
        out = np.full(len(points_world), np.nan)
        if inside.any():
            out[inside] = _bilinear(self.image.astype(np.float64) / 255.0, u[inside], v[inside])
        return out


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    h, w = img.shape
    u, v = np.clip(u, 0, w - 1), np.clip(v, 0, h - 1)
    u0, v0 = np.minimum(np.floor(u).astype(int), w - 2), np.minimum(np.floor(v).astype(int), h - 2)
    fu, fv = u - u0, v - v0
    top = img[v0, u0] * (1 - fu) + img[v0, u0 + 1] * fu
    bottom = img[v0 + 1, u0] * (1 - fu) + img[v0 + 1, u0 + 1] * fu
    return top * (1 - fv) + bottom * fv
