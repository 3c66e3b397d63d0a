"""Register a colour image to the depth camera, pixel by pixel (Azure Kinect, no alignment).

Open3D can only warp depth into the colour camera. When the cell wants frames in
the depth camera's geometry (``align_depth_to_colour: false``, the seed cell's
640x576 NFOV mode) every valid depth pixel is back-projected through the depth
camera's lens model, moved into the colour camera with ``T_colour_depth`` and
projected into the colour image, whose colour it takes. Pixels without depth, or
that fall outside the colour image, are black. Occlusion between the two
viewpoints (a few mm apart) is not resolved: near depth edges a pixel may take the
colour of the surface behind.
"""

import cv2
import numpy as np


class ColourToDepth:
    """Maps colour images into the depth camera; build once per calibration (it caches the rays)."""

    def __init__(self, depth_K, depth_distortion, depth_size: tuple[int, int], colour_K, colour_distortion,
                 T_colour_depth):
        w, h = depth_size
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        pixels = np.column_stack([u.ravel(), v.ravel()]).reshape(-1, 1, 2)
        # Undistorted normalised coordinates of every depth pixel: (x/z, y/z) of its ray.
        self._rays = cv2.undistortPoints(pixels, np.asarray(depth_K, float),
                                         np.asarray(depth_distortion, float)).reshape(-1, 2)
        self._size = (w, h)
        self._colour_K = np.asarray(colour_K, float)
        self._colour_dist = np.asarray(colour_distortion, float)
        self._T = np.asarray(T_colour_depth, float)

    def __call__(self, colour: np.ndarray, depth_raw: np.ndarray, depth_scale: float) -> np.ndarray:
        """Colour (H_d, W_d, 3) uint8 in the depth camera's pixels."""
        w, h = self._size
        z = depth_raw.reshape(-1).astype(np.float64) / depth_scale
        valid = np.flatnonzero(z > 0)
        out = np.zeros((h * w, 3), np.uint8)
        if valid.size == 0:
            return out.reshape(h, w, 3)
        p_depth = np.column_stack([self._rays[valid] * z[valid, None], z[valid]])
        p_colour = p_depth @ self._T[:3, :3].T + self._T[:3, 3]
        in_front = p_colour[:, 2] > 0
        valid, p_colour = valid[in_front], p_colour[in_front]
        uv, _ = cv2.projectPoints(p_colour.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self._colour_K,
                                  self._colour_dist)
        uv = np.rint(uv.reshape(-1, 2)).astype(np.int64)
        ch, cw = colour.shape[:2]
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < cw) & (uv[:, 1] >= 0) & (uv[:, 1] < ch)
        out[valid[inside]] = colour[uv[inside, 1], uv[inside, 0]]
        return out.reshape(h, w, 3)
