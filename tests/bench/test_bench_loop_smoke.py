"""`cell bench loop` end to end, briefly: the real CLI, the fake controller, the tactile feed."""

import json
import subprocess
import sys
from pathlib import Path

from bench.loop import SUMMARY_KEYS

ROOT = Path(__file__).resolve().parents[2]


def test_bench_loop_writes_its_summary(tmp_path):
    out = tmp_path / "loop.json"
    cmd = [sys.executable, "-m", "controller.cli", "bench", "loop", "--json", str(out), "--seconds", "2",
           "--rt", "off", "--host", "127.0.0.7", "--zenoh-samples", "0"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=80)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(out.read_text())
    summary = result["summary"]
    assert tuple(summary) == SUMMARY_KEYS
    assert summary["cycles"] == 1000 and summary["rt_scheduling"] is False
    assert isinstance(summary["missed_deadlines"], int)
    # the loop's own compute beside the period error, and the bare loop run just before and after
    assert 0 < summary["step_cpu_p50_ms"] <= summary["step_cpu_p99_ms"] <= summary["step_cpu_max_ms"]
    assert sum(summary["miss_causes"].values()) == summary["missed_deadlines"]
    assert isinstance(summary["bare_missed_before"], int) and isinstance(summary["bare_missed_after"], int)
    assert result["details"]["runs"][0]["details"]["bare_loop_before"]["cycles"] == 1000
    assert summary["period_error_p50_ms"] <= summary["period_error_p999_ms"] <= summary["period_error_max_ms"]
    assert summary["zenoh_rtt_p50_ms"] is None and "skipped" in result["details"]["zenoh"]
    touches = result["details"]["runs"][0]["details"]["contacts"]
    # at least one touch stopped on its contact; how fast is the real benchmark's business (with
    # SCHED_FIFO), not this smoke test's on a shared machine with the default scheduler
    assert touches >= 1 and isinstance(summary["guarded_stop_cycles_max"], int)
