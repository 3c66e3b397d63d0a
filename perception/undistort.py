"""Lens distortion removed from whole RGB-D frames, for algorithms that project through a pinhole ``K``.

The rectified images keep the same ``K`` (``cv2.initUndistortRectifyMap`` with the new
camera matrix equal to the old), so a pixel of the output is where the pinhole ``K``
projects its ray. Depth stays z along the optical axis: rectification turns rays within
the same camera, it does not move the camera. Depth is resampled nearest-neighbour (a
blend of a foreground and a background depth would be a flying pixel); colour bilinear.
"""

from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError


@dataclass(frozen=True)
class Undistorter:
    """Remaps for one image size and lens (pixel maps, float32 (H, W))."""

    map_x: np.ndarray
    map_y: np.ndarray

    def depth(self, depth: np.ndarray) -> np.ndarray:
        import cv2

        return cv2.remap(depth, self.map_x, self.map_y, cv2.INTER_NEAREST, borderValue=0)

    def colour(self, colour: np.ndarray) -> np.ndarray:
        import cv2

        return cv2.remap(colour, self.map_x, self.map_y, cv2.INTER_LINEAR, borderValue=0)


def undistorter(K: np.ndarray, distortion, image_shape: tuple[int, int]) -> Undistorter | None:
    """Remaps that remove ``distortion`` (OpenCV order k1, k2, p1, p2[, k3...]) from images of
    ``image_shape`` (H, W) taken through ``K`` (px); None when there is nothing to remove."""
    if distortion is None or not np.any(distortion):
        return None
    import cv2

    K = np.asarray(K, np.float64)
    if K.shape != (3, 3):
        raise PerceptionError(f"K must be 3x3 to undistort; got shape {K.shape}")
    h, w = image_shape
    map_x, map_y = cv2.initUndistortRectifyMap(K, np.asarray(distortion, np.float64), None, K, (w, h),
                                               cv2.CV_32FC1)
    return Undistorter(map_x, map_y)
