"""Quick run of the declutter benchmark: one scene, a budget of one action."""

import json

import bench.declutter as bench

SUMMARY_KEYS = {"scenes", "success_rate", "actions_mean", "actions_over_minimum_mean", "baseline_actions_mean",
                "baseline_success_rate", "target_disturbed_max_m", "time_mean_s"}


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--scenes", "1", "--seed", "5", "--budget", "1", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert SUMMARY_KEYS <= set(report["summary"]) and report["summary"]["scenes"] == 1
    scene = report["scenes"][0]
    assert scene["minimum"] is not None and scene["minimum"] <= scene["baseline_symbolic"]
    assert scene["ours"]["actions"] <= 1 and 0.0 <= scene["ours"]["visible_fraction"] <= 1.0
    assert json.loads(capsys.readouterr().out)["scenes"] == 1


def test_bad_arguments_are_refused(capsys):
    assert bench.main(["--scenes", "0"]) == 2
    assert "--scenes 0" in capsys.readouterr().err
