"""OpenPose-style keypoints: parsing, and lifting to 3D against a known projection."""

import json

import numpy as np
import pytest

from core.errors import PerceptionError
from perception.keypoints import lift_keypoints, load_keypoints, openpose_frame, project_points

K = np.array([[500.0, 0, 160.0], [0, 480.0, 120.0], [0, 0, 1]])


def test_lifting_inverts_the_projection():
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.1, 0.1, (21, 2)), rng.uniform(0.4, 0.8, 21)])
    depth = np.zeros((240, 320))
    px = project_points(points, K)
    for (x, y), z in zip(px, points[:, 2]):
        depth[int(round(y)) - 2:int(round(y)) + 3, int(round(x)) - 2:int(round(x)) + 3] = z
    kp = np.column_stack([px, np.ones(21)])
    lifted = lift_keypoints(kp, depth, K, window=0)
    # the depth is read at the rounded pixel, the ray goes through the exact one
    np.testing.assert_allclose(lifted, points, atol=1e-9)


def test_keypoints_without_depth_confidence_or_outside_are_dropped():
    depth = np.zeros((240, 320))
    depth[100:110, 100:110] = 0.5
    kp = np.array([[105, 105, 0.9], [105, 105, 0.0], [10, 10, 1.0], [400, 10, 1.0]])
    lifted = lift_keypoints(kp, depth, K)
    assert lifted.shape == (1, 3) and lifted[0, 2] == 0.5


def test_window_median_fills_a_keypoint_on_a_depth_hole():
    depth = np.full((240, 320), 0.6)
    depth[50, 50] = 0.0
    assert lift_keypoints(np.array([[50, 50, 1.0]]), depth, K)[0, 2] == 0.6


def test_load_openpose_list_and_directory(tmp_path):
    frames = [openpose_frame(np.array([[1.0, 2.0], [3.0, 4.0]])), openpose_frame(np.zeros((0, 2)))]
    (tmp_path / "kp.json").write_text(json.dumps({"frames": frames}))
    loaded = load_keypoints(tmp_path / "kp.json")
    assert loaded[0].tolist() == [[1, 2, 1], [3, 4, 1]] and loaded[1].shape == (0, 3)
    folder = tmp_path / "openpose"
    folder.mkdir()
    for i, f in enumerate(frames):
        (folder / f"{i:012d}_keypoints.json").write_text(json.dumps(f))
    assert [k.shape for k in load_keypoints(folder)] == [(2, 3), (0, 3)]


def test_bad_keypoint_files_name_the_problem(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps([{"people": [{"hand_right_keypoints_2d": [1, 2]}]}]))
    with pytest.raises(PerceptionError, match="x, y, c triples"):
        load_keypoints(tmp_path / "bad.json")
    with pytest.raises(PerceptionError, match="does not exist"):
        load_keypoints(tmp_path / "missing.json")
    (tmp_path / "garbled.json").write_text("{")
    with pytest.raises(PerceptionError, match="not valid JSON"):
        load_keypoints(tmp_path / "garbled.json")
