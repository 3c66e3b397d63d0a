"""The exports: PLY colours per type, the NPZ temporal log, the PNG strip."""

import cv2
import numpy as np

from core.transforms import make_T
from perception.tactile_log import GRASPED, IN, NONE, ON, UNDER, TactileLog
from perception.tactile_log.export import overlay, write_npz, write_ply, write_strip

EXPECTED = {GRASPED: (0, 255, 0), UNDER: (255, 0, 0), ON: (0, 0, 255), IN: (255, 255, 0), NONE: (255, 255, 255)}


def test_ply_colours_follow_the_types(tmp_path):
    import open3d as o3d

    types = np.array([GRASPED, UNDER, ON, IN, NONE], np.uint8)
    points = np.arange(15, dtype=float).reshape(5, 3) * 0.01
    write_ply(tmp_path / "log.ply", points, types)
    cloud = o3d.io.read_point_cloud(str(tmp_path / "log.ply"))
    np.testing.assert_allclose(np.asarray(cloud.points), points, atol=1e-6)
    rgb = np.round(np.asarray(cloud.colors) * 255).astype(int)
    assert [tuple(c) for c in rgb] == [EXPECTED[int(t)] for t in types]


def test_npz_holds_the_temporal_log(tmp_path):
    log = TactileLog(np.zeros((2, 3)))
    log.add(0.0, np.array([GRASPED, ON]))
    log.add(0.1, np.array([GRASPED, UNDER]))
    log.add(0.2, np.array([NONE, ON]))
    data = np.load(write_npz(tmp_path / "log.npz", log, [np.eye(4)] * 3))
    assert data["labels"].tolist() == [[GRASPED, ON], [GRASPED, UNDER], [NONE, ON]]
    assert data["labels_sta"][1].tolist() == [GRASPED, NONE] and int(data["dominant"]) == ON
    assert data["counts"][0, GRASPED] == 2 and data["first_t_s"][1, UNDER] == 0.1
    assert data["poses"].shape == (3, 4, 4) and list(data["type_names"])[GRASPED] == "grasped"


def test_strip_draws_type_colours_on_the_frames(tmp_path):
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    colour = np.zeros((48, 64, 3), np.uint8)
    img = overlay(colour, np.array([[0.0, 0.0, 0.0]]), make_T(t=[0, 0, 1.0]), np.array([UNDER]), K)
    assert tuple(img[24, 32]) == EXPECTED[UNDER] and tuple(colour[24, 32]) == (0, 0, 0)
    path = write_strip(tmp_path / "strip.png", [img, img, img], height=48)
    strip = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    assert strip.shape == (48, 192, 3) and tuple(strip[24, 32 + 64]) == EXPECTED[UNDER]
