"""Conversions to Open3D objects (Open3D is imported lazily: it is heavy)."""

import numpy as np


def o3d():
    import open3d

    return open3d


def point_cloud(points: np.ndarray):
    lib = o3d()
    return lib.geometry.PointCloud(lib.utility.Vector3dVector(points))


def rms_radius(points: np.ndarray) -> float:
    return float(np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean()))
