"""Colour registered to the depth camera (Azure Kinect without alignment)."""

import numpy as np

from drivers.camera import ColourToDepth

K = np.array([[100.0, 0, 8.0], [0, 100.0, 6.0], [0, 0, 1]])
NO_LENS = np.zeros(8)


def colour_pattern():
    colour = np.zeros((12, 16, 3), np.uint8)
    colour[..., 0] = np.arange(16)[None, :] * 10
    colour[..., 1] = np.arange(12)[:, None] * 10
    return colour


def test_coincident_cameras_copy_colour_where_there_is_depth():
    register = ColourToDepth(K, NO_LENS, (16, 12), K, NO_LENS, np.eye(4))
    depth = np.full((12, 16), 1000, np.uint16)
    depth[0, 0] = 0
    out = register(colour_pattern(), depth, 1000.0)
    expected = colour_pattern()
    expected[0, 0] = 0  # no depth: no colour
    np.testing.assert_array_equal(out, expected)


def test_a_colour_camera_1cm_to_the_side_shifts_colour_by_fx_times_baseline_over_depth():
    T = np.eye(4)
    T[0, 3] = 0.01  # depth points move +1 cm in x in the colour frame: u_colour = u_depth + 100 * 0.01 / 1
    register = ColourToDepth(K, NO_LENS, (16, 12), K, NO_LENS, T)
    out = register(colour_pattern(), np.full((12, 16), 1000, np.uint16), 1000.0)
    np.testing.assert_array_equal(out[:, :15], colour_pattern()[:, 1:])
    assert not out[:, 15].any()  # falls outside the colour image
