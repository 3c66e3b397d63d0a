"""SIGTERM to `cell run --sim` (the real client stacks): the robots stop, the fake UR controller
and the Panda bridge it owns end with it, the run directory closes cleanly, and `--resume`
continues from the last phase done."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from config.loader import read_yaml
from tests.process_support import pid_alive

ROOT = Path(__file__).resolve().parents[2]


def _events(run: Path) -> list[dict]:
    path = run / "events.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def test_sigterm_stops_the_cell_closes_the_run_and_resume_completes(tmp_path):
    data = read_yaml(ROOT / "config" / "sim_light.yaml")
    data["simulation"]["clutter_count"] = 1
    data["exploration"] = {"budget_views": 1, "budget_touches": 2, "budget_touches_transparent": 4}
    data["operating"]["enabled"] = False
    data.setdefault("supervisor", {})["ambiguity_rounds"] = 0  # the signal is under test
    config = tmp_path / "sim.yaml"
    config.write_text(yaml.safe_dump(data))
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "controller.cli", "run", "--sim", "--config", str(config), "--seed", "1",
           "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120
        run = None
        while True:  # until explore has started (declutter is done), then SIGTERM
            assert time.monotonic() < deadline and proc.poll() is None, "the cycle never reached explore"
            run = next(iter(runs.iterdir()), None) if runs.exists() else None
            if run and any(e["kind"] == "phase_enter" and e["phase"] == "explore" for e in _events(run)):
                break
            time.sleep(0.1)  # pacing the poll
        children = _children(proc.pid)
        assert len(children) >= 2  # the fake UR controller and the Panda bridge
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 4, out[-2000:]  # stopped
    assert "--resume" in out
    events = _events(run)
    assert events[-1]["kind"] == "closed"
    assert any(e["kind"] == "command" and e.get("source") == "SIGTERM" for e in events)
    assert not [c for c in children if pid_alive(c)], "a child process outlived the supervisor"
    assert (run / "phases" / "declutter" / "done.json").exists()

    resumed = subprocess.run([sys.executable, "-m", "controller.cli", "run", "--resume", str(run)], cwd=ROOT,
                             capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert resumed.returncode == 0, resumed.stdout[-2000:] + resumed.stderr[-2000:]
    entered = [e["phase"] for e in _events(run) if e["kind"] == "phase_enter"]
    assert entered.count("declutter") == 1  # not redone
    assert (run / "report.json").exists()
