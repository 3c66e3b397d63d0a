"""Lens distortion removed from RGB-D frames: a ray lands where the pinhole K projects it."""

import cv2
import numpy as np
import pytest

from perception.undistort import undistorter

K = np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
DISTORTION = [0.08, -0.04, 0.0004, -0.0003, 0.006]  # config/sim.yaml's lens


def test_a_ray_lands_on_its_pinhole_pixel_with_its_depth():
    ray = np.array([[0.45, -0.33, 1.0]])  # towards a corner, where distortion moves pixels most
    seen, _ = cv2.projectPoints(ray, np.zeros(3), np.zeros(3), K, np.array(DISTORTION))
    u, v = np.round(seen.ravel()).astype(int)
    depth = np.zeros((240, 320), np.uint16)
    depth[v - 2:v + 3, u - 2:u + 3] = 1234
    out = undistorter(K, DISTORTION, depth.shape).depth(depth)
    rows, cols = np.nonzero(out)
    pinhole = (K @ ray[0])[:2]
    assert np.array([cols.mean(), rows.mean()]) == pytest.approx(pinhole, abs=1.0)
    assert np.all(out[rows, cols] == 1234)  # nearest neighbour: no blended (flying) depths
    assert abs(float(np.hypot(u - pinhole[0], v - pinhole[1]))) > 3  # the lens did move it


def test_no_distortion_needs_no_remap():
    assert undistorter(K, [], (240, 320)) is None and undistorter(K, [0.0] * 5, (240, 320)) is None
