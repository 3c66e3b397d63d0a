"""``cell run`` without ``--sim``: it honours ``--config`` and says precisely what is missing."""

import yaml

from config.loader import read_yaml, shipped_path
from controller.cli import main


def test_run_without_sim_checks_the_named_config(tmp_path, capsys):
    data = read_yaml(shipped_path("cell"))
    data["ur5"]["rtde_frequency_hz"] = 500  # a CB3 UR5 cannot stream that
    bad = tmp_path / "cell.yaml"
    bad.write_text(yaml.safe_dump(data))
    assert main(["run", "--config", str(bad)]) == 1
    err = capsys.readouterr().err
    assert str(bad) in err and "rtde_frequency_hz" in err


def test_run_without_sim_names_what_is_missing(capsys):
    assert main(["run", "--config", str(shipped_path("cell"))]) == 1
    err = capsys.readouterr().err
    assert "is valid" in err and "ur5 (ur5 at 192.168.1.10)" in err and "cycle is not built" in err
    assert "cell doctor --config" in err and "not built" in err and "drivers" in err
