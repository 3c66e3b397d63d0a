"""Quick run of the exploration benchmark: one scene, opaque, two strategies, a fifth of the budget
(no pose estimate: S-TIQF takes tens of seconds; tests/controller/test_explore_pose.py covers active_pose)."""

import json

import bench.exploration as bench


def test_benchmark_smoke(tmp_path, capsys):
    out = tmp_path / "explore.json"
    assert bench.main(["--json", str(out), "--objects", "1", "--strategies", "active,uniform",
                       "--materials", "opaque", "--budget-scale", "0.2", "--pose-for", ""]) == 0
    report = json.loads(out.read_text())
    assert set(report["summary"]) == {"active", "uniform"}
    cell = report["summary"]["active"]["opaque"]
    assert {"coverage_final", "cd_observed_final_cm", "actions"} <= set(cell)
    assert cell["cd_final_cm"] > 0 and "cd_final_std_cm" in cell  # the reconstructed model against the truth
    assert "pose_adi_cm" not in cell  # not asked for: absent, not faked
    assert 0.0 < cell["coverage_final"] <= 1.0 and cell["actions"] >= 1
    assert report["decision_time_median_s"] > 0
    assert report["protocol"]["oracle_used"]
    assert out.with_suffix(".png").stat().st_size > 1000
    assert '"summary"' in capsys.readouterr().out
