"""`cell bench zenoh_rtt --baseline` briefly: the bridge's state round trip and the raw Zenoh one."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_zenoh_rtt_reports_the_raw_baseline_and_the_ratio(tmp_path):
    out = tmp_path / "rtt.json"
    cmd = [sys.executable, "-m", "controller.cli", "bench", "zenoh_rtt", "--samples", "20", "--baseline",
           "--json", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    assert result["bridge"]["samples"] == result["raw_zenoh"]["samples"] == 20
    assert result["p99_ratio"] == result["bridge"]["p99_ms"] / result["raw_zenoh"]["p99_ms"]
