"""`cell tactile-log` on a recording of `cell camera record --sim` and on a demonstration recording."""

import json

import numpy as np
import pytest

from controller.cli import main
from sim_fakes.demos import generate_dataset

OUTPUTS = ("tactile_log.ply", "tactile_log.npz", "tactile_log_strip.png", "summary.json")


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("tl_cli") / "rec"
    assert main(["camera", "record", "--sim", "--seconds", "0.07", "--out", str(out)]) == 0
    return out


def test_log_of_a_camera_record_sim_recording(sim_recording, tmp_path, capsys):
    out = tmp_path / "log"
    assert main(["tactile-log", str(sim_recording), "--sim-target", "--out", str(out)]) == 0
    assert all((out / name).is_file() for name in OUTPUTS) and (out / "model.ply").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == 2 and summary["points"] == 1500
    # the shipped scene leans a slab on the target and rests a lid on it: both are "on" contacts
    assert summary["dominant_object_type"] == "on" and summary["points_per_type_sta"]["on"] > 0
    captured = capsys.readouterr()
    assert "2/2 frames" in captured.err and "dominant object contact: on" in captured.out


def test_log_of_a_demonstration_with_keypoints(tmp_path):
    rec = generate_dataset(tmp_path / "data", 3, ["hammer_strike"], frames=10)[0]
    out = tmp_path / "log"
    assert main(["tactile-log", str(rec), "--model", str(rec / "model.ply"), "--keypoints",
                 str(rec / "keypoints.json"), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dominant_object_type"] == "under"
    assert summary["points_per_type_sta"]["grasped"] > 0 and summary["points_per_type_sta"]["under"] > 0
    log = np.load(out / "tactile_log.npz")
    assert log["labels"].shape == (10, 1500) and log["poses"].shape == (10, 4, 4)


def test_missing_pose_or_model_is_a_clear_error(sim_recording, tmp_path, capsys):
    assert main(["tactile-log", str(sim_recording), "--out", str(tmp_path / "x")]) == 1
    assert "give --model MESH" in capsys.readouterr().err
    mesh = tmp_path / "box.ply"
    from sim_fakes.demos import write_mesh_ply
    from sim_fakes.world.mesh_builders import box
    write_mesh_ply(mesh, [box((0.05, 0.05, 0.05))])
    assert main(["tactile-log", str(sim_recording), "--model", str(mesh), "--out", str(tmp_path / "y")]) == 1
    err = capsys.readouterr().err
    assert "first_pose.json does not exist" in err and "--first-pose FILE" in err
