"""Quick run of the pipeline benchmark: one scene with no clutter, the in-process cell, tiny budgets."""

import json

import yaml

import bench.pipeline as bench
from config.loader import load_config, shipped_path


def tiny_config(tmp_path):
    cfg = load_config(shipped_path("sim"))
    cfg.simulation.clutter_count = cfg.simulation.resting_on_target = cfg.simulation.leaning_on_target = 0
    ex = cfg.exploration
    ex.budget_views, ex.budget_touches, ex.budget_touches_transparent, ex.view_candidates = 1, 1, 2, 8
    cfg.supervisor.ambiguity_rounds = 0  # one registration only: the loop has its own test
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    return path


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "pipeline.json"
    assert bench.main(["--json", str(out), "--scenes", "1", "--seed", "0", "--stack", "direct",
                       "--config", str(tiny_config(tmp_path)), "--keep-runs", str(tmp_path / "runs")]) == 0
    report = json.loads(out.read_text())
    assert set(report["summary"]) == {"scenes", "success_rate", "add_median_m", "adi_median_m", "scale_err_median",
                                      "cycle_time_median_s", "sim_time_median_s"}
    scene = report["scenes"][0]
    assert scene["material"] == "opaque" and scene["state"] in ("complete", "held")
    assert report["summary"]["scenes"] == 1 and 0.0 <= report["summary"]["success_rate"] <= 1.0
    assert scene["cycle_time_s"] > 0 and scene["sim_time_s"] > 0  # the simulated robots' clock moved
    assert scene["phases"]["explore"]["sim_s"] > 0 and scene["phases"]["explore"]["wall_s"] > 0
    if scene["state"] == "complete":  # scored against the truth, whatever the score
        assert scene["add_m"] > 0 and isinstance(scene["success"], bool)
        assert scene["ambiguity"]["rounds"] == 0  # bounded by supervisor.ambiguity_rounds
    else:
        assert scene["reason"]
    assert '"summary"' in capsys.readouterr().out
