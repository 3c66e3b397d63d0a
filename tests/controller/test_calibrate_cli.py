"""``cell calibrate --sim``: a rejected calibration keeps the calibration file and says what to do."""

import json

import yaml

from config.loader import shipped_path
from controller.cli import main


def test_too_few_touches_are_reported_and_the_previous_file_is_kept(tmp_path, capsys):
    data = yaml.safe_load(shipped_path("sim").read_text())
    data["calibration"] = {"extrinsic_file": "cam.yaml"}
    (tmp_path / "cell.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "cam.yaml").write_text("T_flange_camera: {xyz: [0, 0.06, 0.045], rpy: [0, 0, 0]}\n")
    before = (tmp_path / "cam.yaml").read_text()
    rc = main(["calibrate", "--sim", "--config", str(tmp_path / "cell.yaml"), "--views", "3", "--touches", "0",
               "--report", str(tmp_path / "report"), "--json", str(tmp_path / "out.json")])
    assert rc == 1
    assert (tmp_path / "cam.yaml").read_text() == before and sorted(p.name for p in tmp_path.glob("cam*")) == ["cam.yaml"]
    report = json.loads((tmp_path / "out.json").read_text())
    assert not report["ok"] and not report["written"]
    assert any("--touches" in p for p in report["insitu"]["problems"])  # what to do next
    assert (tmp_path / "report" / "calibration.md").is_file() and (tmp_path / "report" / "calibration.png").is_file()
    assert "REJECTED" in capsys.readouterr().out
