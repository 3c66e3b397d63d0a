"""The run's report: what happened (states, holds, faults, retries), what each phase found
and how long it took, and, in simulation, how the estimate compares with the ground truth.

Written when the cycle completes, into the run directory: ``report.json`` (everything),
``report.md`` (for people, with the phases' figures linked). Each phase lists the figures it
wrote in its summary's ``figures`` (paths relative to the run directory).
"""

from collections import Counter
from dataclasses import asdict

from controller.supervisor.run_record import atomic_write, to_json


def cycle_record(events: list[dict]) -> dict:
    """Counts and timings from the event log."""
    states = [e for e in events if e["kind"] == "state"]
    holds = [e for e in states if e["to"] == "holding"]
    phases = {}
    for e in events:
        if e["kind"] == "phase_exit":
            p = phases.setdefault(e["phase"], {"attempts": 0, "wall_s": 0.0, "outcomes": []})
            p["attempts"] += 1
            p["wall_s"] = round(p["wall_s"] + e["wall_s"], 3)
            p["outcomes"].append(e["outcome"])
    t = [e["t_mono_ns"] for e in events]
    return {
        "events": len(events),
        "holds": [{"seq": e["seq"], "reason": e["reason"]} for e in holds],
        "commands": dict(Counter(e["command"] for e in events if e["kind"] == "command")),
        "errors": [e.get("error", "") for e in events if e["kind"] == "error"],
        "phases": phases,
        "wall_s_since_first_event": round((t[-1] - t[0]) / 1e9, 3) if t else 0.0,
    }


def write_report(supervisor, config, job) -> dict:
    record = supervisor.record
    truth = getattr(supervisor.devices, "truth_report", None)  # the simulated cell's oracle, for scoring only
    report = {
        "job": asdict(job),
        "cell": config.name,
        "outcome": "complete",  # written while completing: only a finished cycle gets a report
        "cycle": cycle_record(record.events()),
        "results": [{"phase": name, **supervisor.results[name]} for name in
                    [ph.name for ph in supervisor.phases] if name in supervisor.results],
        "ground_truth": truth(supervisor.results, record.path) if truth else None,
    }
    atomic_write(record.path / "report.json", to_json(report).encode())
    atomic_write(record.path / "report.md", markdown(report).encode())
    return report


def markdown(report: dict) -> str:
    lines = [f"# Cycle report: {report['cell']} ({'simulated' if report['job']['sim'] else 'real'} cell)", "",
             f"Seed {report['job']['seed']}, target category {report['job'].get('category') or 'unknown'}.", "",
             "| phase | attempts | wall s | actions | outcome |", "|---|---|---|---|---|"]
    for summary in report["results"]:
        name = summary["phase"]
        timing = report["cycle"]["phases"].get(name, {})
        lines.append(f"| {name} | {summary.get('attempts', 1)} | {timing.get('wall_s', summary.get('wall_s', ''))} | "
                     f"{summary.get('actions', {})} | {summary.get('outcome', 'done')} |")
    holds = report["cycle"]["holds"]
    lines += ["", f"Holds: {len(holds)}" + "".join(f"\n- {h['reason']}" for h in holds)]
    truth = report.get("ground_truth")
    if truth:
        lines += ["", "## Against the ground truth (simulation only)", ""]
        lines += [f"- {key}: {value}" for key, value in truth.items() if not isinstance(value, (dict, list))]
    figures = [f for summary in report["results"] for f in summary.get("figures", [])]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"
