"""`cell bench franka_loop` briefly: the bridge with the libfranka backend on the stand-in, and the bare baseline."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_franka_loop_reports_both_loops_and_the_ratio(tmp_path):
    out = tmp_path / "franka.json"
    cmd = [sys.executable, "-m", "controller.cli", "bench", "franka_loop", "--seconds", "1", "--baseline",
           "--json", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    for run in ("bare", "bridge"):
        r = result[run]
        assert r["cycles"] > 100 and r["period_error_ms"]["p50"] <= r["period_error_ms"]["max"]
    assert result["bridge"]["servo_received"] > 0 and result["p99_period_error_ratio"] > 0
