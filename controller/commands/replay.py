"""``cell replay RUN_DIR``: print a run's report and open its rerun recording (docs/operating.md)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from core.errors import CellError


def _summary(run_dir: Path) -> str:
    """report.md when the cycle completed; otherwise what the event log says."""
    report = run_dir / "report.md"
    if report.is_file():
        return report.read_text(encoding="utf-8")
    from controller.operating.recording.rrd import read_events
    from controller.report import cycle_record

    events = read_events(run_dir)
    states = [e["to"] for e in events if e["kind"] == "state"]
    cycle = cycle_record(events)
    lines = [f"# Run {run_dir.name} (no report: the cycle did not complete)", "",
             f"Last state: {states[-1] if states else 'idle'}; {cycle['events']} events.", "",
             "| phase | attempts | wall s | outcomes |", "|---|---|---|---|"]
    lines += [f"| {p} | {v['attempts']} | {v['wall_s']} | {', '.join(v['outcomes'])} |"
              for p, v in cycle["phases"].items()]
    lines += ["", f"Holds: {len(cycle['holds'])}"] + [f"- {h['reason']}" for h in cycle["holds"]]
    return "\n".join(lines) + "\n"


def _viewer() -> str | None:
    local = Path(sys.executable).with_name("rerun")
    return str(local) if local.is_file() else shutil.which("rerun")


def _cmd_replay(args) -> int:
    run_dir = Path(args.run_dir)
    if not (run_dir / "events.jsonl").is_file():
        raise CellError(f"{run_dir}: not a run directory (no events.jsonl); give one that `cell run` wrote")
    print(_summary(run_dir))
    from controller.operating.recording import RECORDING, write_recording

    rrd = run_dir / RECORDING
    if args.rebuild or not rrd.is_file():
        write_recording(run_dir)
        print(f"recording written: {rrd}")
    viewer = _viewer()
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if args.no_open or not display or viewer is None:
        why = "no display" if not display else ("no rerun viewer installed" if viewer is None else "--no-open")
        print(f"open the recording ({why} here): {viewer or 'rerun'} {rrd}")
        return 0
    subprocess.Popen([viewer, str(rrd)], start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print(f"opened {rrd} in the rerun viewer")
    return 0


def register(sub) -> None:
    p = sub.add_parser("replay", help="print a run's report and open its rerun recording (run.rrd)")
    p.add_argument("run_dir")
    p.add_argument("--rebuild", action="store_true", help="write run.rrd again from the run directory")
    p.add_argument("--no-open", action="store_true", help="only print the command that opens it")
    p.set_defaults(func=_cmd_replay)
