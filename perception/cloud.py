"""Depth images to point clouds (camera frame: x right, y down, z forward)."""

import numpy as np

from core.errors import PerceptionError


def depth_to_cloud(depth_raw: np.ndarray, K: np.ndarray, depth_scale: float, *,
                   depth_min_m: float = 0.0, depth_max_m: float = np.inf,
                   colour: np.ndarray | None = None, stride: int = 1):
    """Back-project a depth image into an (N,3) cloud in the camera frame (m).

    ``depth_raw / depth_scale`` is metres along the optical axis; zero means no
    reading. Pixels outside [depth_min_m, depth_max_m] are dropped. Returns
    ``(points, colours, pixels)``: colours (N,3) uint8 or None, and the (N,2)
    integer (row, col) of every point so masks can be applied afterwards.
    """
    depth_raw = np.asarray(depth_raw)
    if depth_raw.ndim != 2:
        raise PerceptionError(f"depth image has shape {depth_raw.shape}; expected (height, width)")
    if depth_scale <= 0:
        raise PerceptionError(f"depth_scale={depth_scale}; it must be positive (1000 for millimetres)")
    rows, cols = np.mgrid[0:depth_raw.shape[0]:stride, 0:depth_raw.shape[1]:stride]
    z = depth_raw[rows, cols].astype(np.float64) / depth_scale
    keep = (z > 0) & (z >= depth_min_m) & (z <= depth_max_m)
    rows, cols, z = rows[keep], cols[keep], z[keep]
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    points = np.column_stack([(cols - cx) * z / fx, (rows - cy) * z / fy, z])
    colours = None
    if colour is not None:
        if colour.shape[:2] != depth_raw.shape:
            raise PerceptionError(f"colour image {colour.shape[:2]} and depth image {depth_raw.shape} differ in size; "
                                  "register colour to depth first")
        colours = colour[rows, cols]
    return points, colours, np.column_stack([rows, cols])
