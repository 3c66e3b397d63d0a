"""`cell camera record` (simulated and through the camera factory) and `cell camera check`."""

import numpy as np
import pytest
import yaml

from config.loader import shipped_path
from controller.cli import main
from drivers.camera import Recording


@pytest.fixture(scope="module")
def sim_recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "sim"
    assert main(["camera", "record", "--sim", "--seconds", "0.05", "--out", str(out)]) == 0
    return out


def test_record_sim_writes_frames_with_flange_poses(sim_recorded, sim_config, capsys):
    rec = Recording.open(sim_recorded)
    assert len(rec.frames) == 2 and rec.intrinsics == sim_config.camera.intrinsics
    assert [f.t_ns for f in rec.frames] == [33_333_333, 66_666_666]  # one simulated period apart
    for f in rec.frames:
        assert f.T_base_flange.shape == (4, 4) and np.allclose(f.T_base_flange[3], [0, 0, 0, 1])
    assert main(["camera", "check", str(sim_recorded)]) == 0
    intr = sim_config.camera.intrinsics
    assert f"2 frames {intr.width}x{intr.height}, 30.0 Hz, 2 with flange pose" in capsys.readouterr().out


def test_record_through_the_factory_copies_a_replay_exactly(sim_recorded, tmp_path):
    config = yaml.safe_load(shipped_path("sim").read_text())
    config["camera"].update(kind="replay", replay_path=str(sim_recorded))
    (tmp_path / "replay.yaml").write_text(yaml.safe_dump(config))
    out = tmp_path / "copy"
    assert main(["camera", "record", "--config", str(tmp_path / "replay.yaml"), "--seconds", "30",
                 "--out", str(out)]) == 0  # stops at the replay's end, long before 30 s
    original, copy = Recording.open(sim_recorded), Recording.open(out)
    assert [f.t_ns for f in copy.frames] == [f.t_ns for f in original.frames]
    for i in range(2):
        np.testing.assert_array_equal(copy.load(i).depth, original.load(i).depth)
        assert copy.frames[i].T_base_flange is None  # no arm connected on this path


def test_errors_are_reported_not_raised(sim_recorded, tmp_path, capsys):
    assert main(["camera", "record", "--sim", "--seconds", "0.05", "--out", str(sim_recorded)]) == 1
    assert "not empty" in capsys.readouterr().err
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "index.json").write_text("{")
    assert main(["camera", "check", str(broken)]) == 1
    assert "not valid JSON" in capsys.readouterr().err
    assert main(["camera", "record", "--out", str(tmp_path / "real")]) == 1  # the shipped cell: a Kinect
    assert "libk4a" in capsys.readouterr().err
