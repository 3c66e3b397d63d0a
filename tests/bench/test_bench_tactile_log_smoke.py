"""Quick run of the tactile-log benchmark: one demonstration, a few frames."""

import json

import numpy as np

import bench.tactile_log as bench
from controller.cli import main


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "tactile-log", "--json", str(out), "--seed", "1", "--demos", "mug_pour",
                 "--frames", "5", "--plot", str(tmp_path / "log.png")]) == 0  # the CLI maps the dash
    report = json.loads(out.read_text())
    s = report["summary"]
    assert set(s) >= {"precision_baseline", "precision_sta", "recall_sta", "tracking_add_mean_m", "fps"}
    assert set(s["precision_sta"]) == {"grasped", "in", "on", "under", "mean"}
    assert s["fps"] > 0 and 0 <= s["tracking_add_mean_m"] < 0.05
    assert report["demos"][0]["demo"] == "mug_pour" and report["seed_paper"]["precision_sta"]["mean"] == 0.77
    assert (tmp_path / "log.png").stat().st_size > 1000
    assert json.loads(capsys.readouterr().out)["summary"] == s


def test_rates_pool_counts():
    counts = bench.merge([bench.score(np.array(a), np.array(b)) for a, b in [([[1, 2]], [[1, 1]]), ([[2, 0]], [[2, 2]])]])
    assert bench.rates(counts, "pred")["grasped"] == 1.0 and bench.rates(counts, "pred")["on"] == 0.5
    assert bench.rates(counts, "true")["on"] == 0.5 and bench.rates(counts, "pred")["in"] is None
