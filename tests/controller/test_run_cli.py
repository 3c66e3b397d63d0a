"""``cell run`` on the real cell: it honours ``--config`` and, without the devices, holds with the reason."""

import json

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


def test_the_real_cell_without_its_devices_holds_at_start_with_the_reason(tmp_path, capsys):
    """No hardware here: the supervisor starts the real drivers from cell.yaml, the first device
    that cannot be reached holds the cell with its driver's message, and the run stays resumable."""
    assert main(["run", "--config", str(shipped_path("cell")), "--runs-dir", str(tmp_path)]) == 3
    out = capsys.readouterr().out
    assert "cell held: starting: cell start failed at ur5" in out and "192.168.1.10" in out
    assert "cell run --resume" in out
    (run,) = tmp_path.iterdir()
    kinds = [json.loads(line)["kind"] for line in (run / "events.jsonl").read_text().splitlines()]
    assert kinds[-2:] == ["exit_held", "closed"]
