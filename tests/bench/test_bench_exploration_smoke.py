"""Quick run of the exploration benchmark: one scene, opaque, two strategies, a fifth of the budget."""

import json

import bench.exploration as bench


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "explore.json"
    assert bench.main(["--json", str(out), "--objects", "1", "--strategies", "active,uniform",
                       "--materials", "opaque", "--budget-scale", "0.2"]) == 0
    report = json.loads(out.read_text())
    assert set(report["summary"]) == {"active", "uniform"}
    cell = report["summary"]["active"]["opaque"]
    assert {"coverage_final", "cd_observed_final_cm", "actions"} <= set(cell)
    assert "cd_final_cm" not in cell  # no reconstruction network yet: absent, not faked
    assert 0.0 < cell["coverage_final"] <= 1.0 and cell["actions"] >= 1
    assert report["decision_time_median_s"] > 0
    assert report["protocol"]["oracle_used"]
    assert out.with_suffix(".png").stat().st_size > 1000
    assert '"summary"' in capsys.readouterr().out
