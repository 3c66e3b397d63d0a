"""Depth images to point clouds (camera frame: x right, y down, z forward)."""

import numpy as np

from core.errors import PerceptionError


def depth_to_cloud(depth_raw: np.ndarray, K: np.ndarray, depth_scale: float, *,
                   depth_min_m: float = 0.0, depth_max_m: float = np.inf,
                   colour: np.ndarray | None = None, stride: int = 1,
                   distortion=None):
    """Back-project a depth image into an (N,3) cloud in the camera frame (m).

    ``depth_raw / depth_scale`` is metres along the optical axis; zero means no
    reading. Pixels outside [depth_min_m, depth_max_m] are dropped. ``K`` is the
    3x3 pinhole matrix (px); ``distortion`` (OpenCV order k1, k2, p1, p2[, k3[, k4,
    k5, k6]]), when given and non-zero, is removed from the pixel coordinates first,
    as real lenses need. ``stride`` keeps every stride-th row and column. Returns
    ``(points, colours, pixels)``: colours (N,3) uint8 or None, and the (N,2)
    integer (row, col) of every point so masks can be applied afterwards.
    """
    depth_raw = np.asarray(depth_raw)
    K = np.asarray(K, dtype=np.float64)
    if depth_raw.ndim != 2:
        raise PerceptionError(f"depth image has shape {depth_raw.shape}; expected (height, width)")
    if K.shape != (3, 3) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise PerceptionError(f"K must be a 3x3 pinhole matrix with positive fx, fy; got {K.tolist()}")
    if depth_scale <= 0:
        raise PerceptionError(f"depth_scale={depth_scale}; it must be positive (1000 for millimetres)")
    if int(stride) != stride or stride < 1:
        raise PerceptionError(f"stride={stride}; it must be a positive integer")
    rows, cols = np.mgrid[0:depth_raw.shape[0]:stride, 0:depth_raw.shape[1]:stride]
    z = depth_raw[rows, cols].astype(np.float64) / depth_scale
    keep = (z > 0) & (z >= depth_min_m) & (z <= depth_max_m)
    rows, cols, z = rows[keep], cols[keep], z[keep]
    x, y = _normalised(cols, rows, K, distortion)
    points = np.column_stack([x * z, y * z, z])
    colours = None
    if colour is not None:
        if colour.shape[:2] != depth_raw.shape:
            raise PerceptionError(f"colour image {colour.shape[:2]} and depth image {depth_raw.shape} differ in size; "
                                  "register colour to depth first")
        colours = colour[rows, cols]
    return points, colours, np.column_stack([rows, cols])


def _normalised(cols: np.ndarray, rows: np.ndarray, K: np.ndarray, distortion) -> tuple[np.ndarray, np.ndarray]:
    """Ray coordinates (x/z, y/z) of pixel centres, lens distortion removed when given."""
    if distortion is None or not np.any(distortion) or cols.size == 0:
        return (cols - K[0, 2]) / K[0, 0], (rows - K[1, 2]) / K[1, 1]
    import cv2  # only real-lens clouds need it

    pixels = np.column_stack([cols, rows]).astype(np.float64).reshape(-1, 1, 2)
    xy = cv2.undistortPoints(pixels, K, np.asarray(distortion, np.float64)).reshape(-1, 2)
    return xy[:, 0], xy[:, 1]
