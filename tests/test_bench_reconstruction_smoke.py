"""Quick run of the reconstruction benchmark and of the training command (tiny sizes)."""

import csv
import json

import pytest
import torch

import bench.reconstruction as bench
from controller.reconstruction_training import run_training
from perception.reconstruction import checkpoint


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "rec.json"
    code = bench.main(["--json", str(out), "--instances", "1", "--categories", "cup,mug",
                       "--figures", str(tmp_path / "img")])
    assert code == 0
    report = json.loads(out.read_text())
    for key in ("summary", "summary_touch_only", "summary_one_view"):
        assert set(report[key]) == {"cup", "mug", "all"}
        assert set(report[key]["all"]) == {"cd_cm", "cd_std_cm", "cd_input_cm", "infer_ms"}
    row = report["rows"][0]
    assert row["cd_cm"] == pytest.approx((row["acc_cm"] + row["comp_cm"]) / 2)  # the stated CD definition
    assert row["cd_input_cm"] == pytest.approx((row["input_acc_cm"] + row["input_comp_cm"]) / 2)
    assert len(report["rows"]) == 2 * 3  # 2 categories x 3 modes x 1 instance
    assert {"met", "value"} == set(report["targets"]["visuo_tactile_cd_below_1.0cm"])
    assert (tmp_path / "img" / "reconstruction_mug.png").stat().st_size > 5000
    assert '"summary"' in capsys.readouterr().out


def test_training_command_writes_checkpoint_log_and_plot(tmp_path):
    torch.set_num_threads(1)
    run = run_training(("cup",), tmp_path / "cup.pt", epochs=2, seed=3, steps_per_epoch=2, batch_size=2,
                       pool_size=1, threads=1, progress=False, command="test")
    rows = list(csv.DictReader(run.log_csv.open()))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    assert run.plot_png.stat().st_size > 5000
    net, meta = checkpoint.load(run.checkpoint)
    assert net.cfg.categories == ("cup",)
    assert meta["seed"] == 3 and meta["data_version"] >= 1 and meta["epochs_done"] == 2
    assert meta["val_cd_cm"] == pytest.approx(float(rows[-1]["val_cd_cm"]), abs=1e-3)
