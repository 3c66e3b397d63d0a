"""depth_to_cloud against numbers worked out by hand."""

import cv2
import numpy as np
import pytest

from core.errors import PerceptionError
from perception.cloud import depth_to_cloud

# fx=100, fy=200, cx=1, cy=1 on a 3x4 image: easy arithmetic.
K = np.array([[100.0, 0, 1.0], [0, 200.0, 1.0], [0, 0, 1]])


def test_back_projection_matches_hand_computation():
    depth = np.zeros((3, 4), np.uint16)
    depth[0, 0] = 500    # (row 0, col 0): z = 0.5 m, x = (0-1)*0.5/100, y = (0-1)*0.5/200
    depth[1, 1] = 1000   # the principal point: straight ahead, z = 1 m
    depth[2, 3] = 2000   # x = (3-1)*2/100 = 0.04, y = (2-1)*2/200 = 0.01
    points, colours, pixels = depth_to_cloud(depth, K, 1000.0)
    assert colours is None
    np.testing.assert_array_equal(pixels, [[0, 0], [1, 1], [2, 3]])
    np.testing.assert_allclose(points, [[-0.005, -0.0025, 0.5], [0, 0, 1.0], [0.04, 0.01, 2.0]], atol=1e-12)


def test_range_truncation_keeps_the_closed_interval_and_drops_zero():
    depth = np.array([[0, 249, 250], [1000, 2880, 2881]], np.uint16)
    points, _, pixels = depth_to_cloud(depth, K, 1000.0, depth_min_m=0.25, depth_max_m=2.88)
    np.testing.assert_array_equal(pixels, [[0, 2], [1, 0], [1, 1]])
    np.testing.assert_allclose(points[:, 2], [0.25, 1.0, 2.88])


def test_colour_follows_its_pixel_and_depth_scale_divides():
    depth = np.zeros((3, 4), np.uint16)
    depth[2, 1] = 4  # depth_scale 4 -> 1 m
    colour = np.zeros((3, 4, 3), np.uint8)
    colour[2, 1] = (10, 20, 30)
    points, colours, _ = depth_to_cloud(depth, K, 4.0, colour=colour)
    np.testing.assert_allclose(points, [[0.0, 1.0 / 200, 1.0]])
    np.testing.assert_array_equal(colours, [[10, 20, 30]])


def test_stride_samples_every_other_pixel():
    depth = np.full((3, 4), 1000, np.uint16)
    _, _, pixels = depth_to_cloud(depth, K, 1000.0, stride=2)
    np.testing.assert_array_equal(pixels, [[0, 0], [0, 2], [2, 0], [2, 2]])


def test_distortion_is_removed_so_points_reproject_to_their_pixels():
    Kd = np.array([[500.0, 0, 320], [0, 500.0, 288], [0, 0, 1]])
    dist = np.array([0.3, -0.1, 0.001, -0.002, 0.01, 0.2, -0.05, 0.02])  # OpenCV rational order
    depth = np.zeros((576, 640), np.uint16)
    depth[[10, 300, 570], [15, 330, 630]] = [800, 1200, 2500]
    points, _, pixels = depth_to_cloud(depth, Kd, 1000.0, distortion=dist)
    uv, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), Kd, dist)
    np.testing.assert_allclose(uv.reshape(-1, 2), pixels[:, ::-1], atol=1e-3)
    np.testing.assert_allclose(points[:, 2], [0.8, 1.2, 2.5])
    plain, _, _ = depth_to_cloud(depth, Kd, 1000.0, distortion=np.zeros(5))
    far_corner = np.linalg.norm(points[2, :2] - plain[2, :2])
    assert far_corner > 0.01  # near the edge the lens bends rays by centimetres at 2.5 m


@pytest.mark.parametrize("kwargs, needle", [
    ({"depth_raw": np.zeros((2, 2, 1), np.uint16)}, "shape"),
    ({"depth_scale": 0}, "depth_scale"),
    ({"K": np.eye(2)}, "3x3"),
    ({"stride": 0}, "stride"),
    ({"colour": np.zeros((2, 3, 3), np.uint8)}, "differ in size"),
])
def test_bad_input_names_the_value(kwargs, needle):
    args = {"depth_raw": np.ones((2, 2), np.uint16), "K": K, "depth_scale": 1000.0} | kwargs
    with pytest.raises(PerceptionError, match=needle):
        depth_to_cloud(args.pop("depth_raw"), args.pop("K"), args.pop("depth_scale"), **args)
