"""The calibration file: a failed or worse calibration keeps it; an accepted one keeps the previous
one with a timestamp; the config loader reads it."""

from datetime import datetime

import numpy as np
import yaml

from calibration.report import store_extrinsic
from calibration.se3 import exp_se3, pose_error
from config.loader import load_config, shipped_path

T_NEW = exp_se3(np.array([0.01, 0.02, -0.03, 0.001, 0.061, 0.044]))


def test_a_rejected_calibration_leaves_the_file_alone(tmp_path):
    path = tmp_path / "T_flange_camera.yaml"
    path.write_text("T_flange_camera: {xyz: [0, 0.06, 0.045], rpy: [0, 0, 0]}\n")
    before = path.read_text()
    written, kept = store_extrinsic(path, T_NEW, accepted=False)
    assert (written, kept) == (False, None)
    assert path.read_text() == before and list(tmp_path.iterdir()) == [path]


def test_an_accepted_calibration_keeps_the_previous_file(tmp_path):
    path = tmp_path / "T_flange_camera.yaml"
    path.write_text("T_flange_camera: {xyz: [0, 0.06, 0.045], rpy: [0, 0, 0]}\n")
    written, kept = store_extrinsic(path, T_NEW, accepted=True, now=datetime(2025, 3, 4, 5, 6, 7))
    assert written and kept == tmp_path / "T_flange_camera.20250304-050607.yaml"
    assert yaml.safe_load(kept.read_text())["T_flange_camera"]["xyz"] == [0, 0.06, 0.045]
    assert yaml.safe_load(path.read_text())["T_flange_camera"]["xyz"] == list(T_NEW[:3, 3])


def test_the_config_reads_the_calibration_file(tmp_path):
    store_extrinsic(tmp_path / "cam.yaml", T_NEW, accepted=True)
    data = yaml.safe_load(shipped_path("sim").read_text())
    data["calibration"] = {"extrinsic_file": "cam.yaml"}
    (tmp_path / "cell.yaml").write_text(yaml.safe_dump(data))
    config = load_config(tmp_path / "cell.yaml")
    assert pose_error(config.panda.T_flange_camera.matrix(), T_NEW)[0] < 1e-9
    (tmp_path / "cam.yaml").unlink()  # not calibrated yet: the nominal mount stands
    assert load_config(tmp_path / "cell.yaml").panda.T_flange_camera.xyz == data["panda"]["T_flange_camera"]["xyz"]
