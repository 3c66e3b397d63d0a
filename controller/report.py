"""The run's report: what happened (states, holds, faults, retries), what each phase found
and how long it took (wall time and, in simulation, the robots' simulated time), how often
an ambiguous estimate sent the cycle back to explore, and, in simulation, how the estimate
compares with the ground truth.

Written when the cycle completes, into the run directory: ``report.json`` (everything),
``report.md`` (for people) and the figures (``controller.report_figures``: the exploration
steps and the estimated model over the observed cloud and the ground truth), linked from
``report.md`` with each phase's own figures (a phase lists them in its summary's ``figures``,
paths relative to the run directory).
"""

from collections import Counter
from dataclasses import asdict

from controller.phases.rounds import ambiguity_rounds, final_estimate, skipped
from controller.supervisor.run_record import atomic_write, to_json


def cycle_record(events: list[dict]) -> dict:
    """Counts and timings from the event log: per phase its attempts, wall and simulated seconds."""
    states = [e for e in events if e["kind"] == "state"]
    holds = [e for e in states if e["to"] == "holding"]
    phases = {}
    for e in events:
        if e["kind"] == "phase_exit":
            p = phases.setdefault(e["phase"], {"attempts": 0, "wall_s": 0.0, "sim_s": None, "outcomes": []})
            p["attempts"] += 1
            p["wall_s"] = round(p["wall_s"] + e["wall_s"], 3)
            if e.get("sim_s") is not None:
                p["sim_s"] = round((p["sim_s"] or 0.0) + e["sim_s"], 3)
            p["outcomes"].append(e["outcome"])
    t = [e["t_mono_ns"] for e in events]
    sims = [p["sim_s"] for p in phases.values() if p["sim_s"] is not None]
    return {
        "events": len(events),
        "holds": [{"seq": e["seq"], "reason": e["reason"]} for e in holds],
        "commands": dict(Counter(e["command"] for e in events if e["kind"] == "command")),
        "errors": [e.get("error", "") for e in events if e["kind"] == "error"],
        "phases": phases,
        "wall_s": round(sum(p["wall_s"] for p in phases.values()), 3),  # in the phases, every attempt
        "sim_s": round(sum(sims), 3) if sims else None,  # the robots' simulated time (None: real cell)
        "wall_s_since_first_event": round((t[-1] - t[0]) / 1e9, 3) if t else 0.0,
    }


def ambiguity_record(results: dict[str, dict], max_rounds: int) -> dict:
    final = final_estimate(results)
    return {"rounds": ambiguity_rounds(results), "max_rounds": max_rounds, "final_estimate": final,
            "final_ambiguous": bool(results.get(final, {}).get("ambiguous")) if final else None,
            "final_reason": results.get(final, {}).get("ambiguity_reason", "") if final else ""}


def write_report(supervisor, config, job) -> dict:
    from controller.report_figures import write_figures

    record = supervisor.record
    truth = getattr(supervisor.devices, "truth_report", None)  # the simulated cell's oracle, for scoring only
    names = [ph.name for ph in supervisor.phases]
    results = {name: supervisor.results[name] for name in names if name in supervisor.results}
    report = {
        "job": asdict(job),
        "cell": config.name,
        "outcome": "complete",  # written while completing: only a finished cycle gets a report
        "cycle": cycle_record(record.events()),
        "results": [{"phase": name, **summary} for name, summary in results.items() if not skipped(summary)],
        "ambiguity": ambiguity_record(results, config.supervisor.ambiguity_rounds),
        "ground_truth": truth(results, record.path) if truth else None,
    }
    report["figures"] = write_figures(record.path, report)
    atomic_write(record.path / "report.json", to_json(report).encode())
    atomic_write(record.path / "report.md", markdown(report).encode())
    return report


def _seconds(value) -> str:
    return "" if value is None else f"{value:.1f}"


def markdown(report: dict) -> str:
    cycle = report["cycle"]
    lines = [f"# Cycle report: {report['cell']} ({'simulated' if report['job']['sim'] else 'real'} cell)", "",
             f"Seed {report['job']['seed']}, target category {report['job'].get('category') or 'unknown'}.", "",
             "| phase | attempts | wall s | robot s | actions | outcome |", "|---|---|---|---|---|---|"]
    for summary in report["results"]:
        name = summary["phase"]
        timing = cycle["phases"].get(name, {})
        lines.append(f"| {name} | {summary.get('attempts', 1)} | {_seconds(timing.get('wall_s', summary.get('wall_s')))}"
                     f" | {_seconds(timing.get('sim_s', summary.get('sim_s')))} | {summary.get('actions', {})} | "
                     f"{summary.get('outcome', 'done')} |")
    lines += ["", f"Cycle: {_seconds(cycle.get('wall_s'))} s wall time in the phases"
              + (f", {_seconds(cycle['sim_s'])} s simulated robot time" if cycle.get("sim_s") is not None else "")
              + f" ({_seconds(cycle['wall_s_since_first_event'])} s from the first event to the last)."]
    amb = report.get("ambiguity")
    if amb:
        still = " (still ambiguous: " + amb["final_reason"] + ")" if amb["final_ambiguous"] else ""
        lines += ["", f"Ambiguity: the estimate sent the cycle back to explore {amb['rounds']} time(s) "
                      f"(at most {amb['max_rounds']}); the answer is {amb['final_estimate']}'s{still}."]
    moved = [r for r in report["results"] if r.get("target_moved")]
    if moved:
        lines += ["", "Target moved: " + "; ".join(f"{r['phase']}: {r['reason']}" for r in moved)]
    holds = cycle["holds"]
    lines += ["", f"Holds: {len(holds)}" + "".join(f"\n- {h['reason']}" for h in holds)]
    truth = report.get("ground_truth")
    if truth:
        lines += ["", "## Against the ground truth (simulation only)", ""]
        lines += [f"- {key}: {value}" for key, value in truth.items() if not isinstance(value, dict)]
    figures = [f for summary in report["results"] for f in summary.get("figures", [])] + report.get("figures", [])
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"
