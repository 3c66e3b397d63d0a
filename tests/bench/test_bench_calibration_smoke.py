"""Quick run of the calibration benchmark: one trial, the grid baseline, three views."""

import json

import bench.calibration as bench


def test_benchmark_smoke(tmp_path):
    out = tmp_path / "cal.json"
    assert bench.main(["--json", str(out), "--trials", "1", "--method", "grid", "--views", "3", "--no-extras"]) == 0
    report = json.loads(out.read_text())
    grid = report["summary"]["grid"]
    assert {"trials", "trans_err_mm_median", "rot_err_deg_median", "trans_err_mm_p95", "time_s_median",
            "sim_time_s_median"} <= set(grid)
    assert grid["trials"] == 1 and grid["sim_time_s_median"] > 0
    assert report["trials"][0]["start_error"]["mm"] > 0  # the start really was off
