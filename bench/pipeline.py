"""Pipeline benchmark (issue 19): whole cycles on seeded simulated scenes, scored against the truth.

    cell bench pipeline --scenes N [--seed S] [--stack direct|protocol] [--config FILE] --json FILE

Each scene is one full cycle through ``controller.cycle.run_cycle``, the code ``cell run --sim``
runs (declutter, explore, reconstruct, estimate and the ambiguity rounds), into a temporary runs
directory (``--keep-runs DIR`` keeps them). Scene k has the seed ``1000 * S + k``; its target's
category runs through all six (in an order drawn from S) and its material alternates opaque,
transparent (``simulation.target_category`` and ``target_material``; the rest of the scene is
the seed's draw). ``cell run --sim --config <run>/config.yaml --seed <scene seed>`` repeats one.

Per scene and overall: success (ADD < 0.1 x the target's diameter against the ground truth,
``controller.assembly.truth``; a cycle that holds or stops counts as a failure), ADI and ADD,
scale error, actions per phase, wall and simulated robot time per phase and per cycle, the end
state and the hold reason, and how often an ambiguous estimate sent the cycle back to explore.
``cycle_time`` is the wall time of the whole ``run_cycle`` call (assembly and report included).
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from config.loader import load_config, shipped_path
from controller.cycle import DEFAULT_SIM_STACK, SIM_STACKS, Job, run_cycle
from controller.report import cycle_record
from controller.supervisor import RunRecord
from sim_fakes.world import CATEGORIES

TARGETS = {"success_rate_min": 0.9, "add_median_max_m": 0.01, "cycle_time_median_max_s": 60.0}
MATERIALS = ("opaque", "transparent")


def parse_args(argv):
    p = argparse.ArgumentParser(prog="cell bench pipeline", description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, type=Path)
    p.add_argument("--scenes", type=int, default=6)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stack", choices=SIM_STACKS, default=DEFAULT_SIM_STACK)
    p.add_argument("--config", type=Path, default=None, help="sim config (default: the shipped sim.yaml)")
    p.add_argument("--keep-runs", type=Path, default=None, help="write the run directories here and keep them")
    args = p.parse_args(argv)
    if args.scenes < 1:
        p.error(f"--scenes {args.scenes}: give at least 1")
    return args


def scene_plan(seed: int, scenes: int) -> list[dict]:
    """Scene seed, target category and material of each scene: every category, both materials."""
    order = np.random.default_rng(seed).permutation(len(CATEGORIES))
    return [{"scene_seed": 1000 * seed + k, "category": CATEGORIES[order[k % len(CATEGORIES)]],
             "material": MATERIALS[k % len(MATERIALS)]} for k in range(scenes)]


def scene_config(base, plan: dict):
    cfg = base.model_copy(deep=True)
    cfg.simulation.target_category = plan["category"]
    cfg.simulation.target_material = plan["material"]
    cfg.operating.enabled = False  # no remote status server per scene (and no port to share between them)
    return cfg


def run_scene(base, plan: dict, stack: str, runs_dir: Path) -> dict:
    cfg = scene_config(base, plan)
    job = Job(sim=True, seed=plan["scene_seed"], category=plan["category"], stack=stack)
    t0 = time.perf_counter()
    try:
        outcome = run_cycle(cfg, job, runs_dir=runs_dir, interactive=False)
    except Exception as exc:  # noqa: BLE001 - a scene that cannot even start is a failed scene, recorded
        return {**plan, "state": "error", "reason": f"{type(exc).__name__}: {exc}", "success": False,
                "cycle_time_s": round(time.perf_counter() - t0, 2)}
    wall = time.perf_counter() - t0
    record = RunRecord.open(outcome.run_dir)
    try:
        cycle = cycle_record(record.events())
    finally:
        record.close()
    row = {**plan, "state": outcome.state.value, "reason": outcome.reason, "run_dir": str(outcome.run_dir),
           "cycle_time_s": round(wall, 2), "phase_wall_s": cycle["wall_s"], "sim_time_s": cycle["sim_s"],
           "phases": {name: {"wall_s": p["wall_s"], "sim_s": p["sim_s"], "attempts": p["attempts"]}
                      for name, p in cycle["phases"].items()},
           "success": False}
    report_file = outcome.run_dir / "report.json"
    if report_file.is_file():
        report = json.loads(report_file.read_text())
        truth = report.get("ground_truth") or {}
        row |= {key: truth.get(key) for key in ("adi_m", "add_m", "success", "success_adi", "scale_error_max",
                                                 "scale_estimate", "diameter_m", "observed_coverage",
                                                 "observed_surface_error_m", "estimate_phase")}
        row["success"] = bool(truth.get("success"))
        row["ambiguity"] = report["ambiguity"]
        for summary in report["results"]:
            row["phases"].setdefault(summary["phase"], {})["actions"] = summary.get("actions", {})
    return row


def _median(rows: list[dict], key: str):
    values = [r[key] for r in rows if r.get(key) is not None]
    return round(float(statistics.median(values)), 5) if values else None


def summarise(rows: list[dict]) -> dict:
    """Success over every scene; the medians over the completed cycles (a held one has no estimate,
    and its time is that of a cycle cut short)."""
    completed = [r for r in rows if r["state"] == "complete"]
    return {"scenes": len(rows),
            "success_rate": round(sum(r["success"] for r in rows) / len(rows), 3),
            "add_median_m": _median(completed, "add_m"),
            "adi_median_m": _median(completed, "adi_m"),
            "scale_err_median": _median(completed, "scale_error_max"),
            "cycle_time_median_s": _median(completed, "cycle_time_s"),
            "sim_time_median_s": _median(completed, "sim_time_s")}


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    base = load_config(args.config or shipped_path("sim"))
    plans = scene_plan(args.seed, args.scenes)
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        runs_dir = args.keep_runs or Path(tmp)
        rows = []
        for plan in plans:
            row = run_scene(base, plan, args.stack, runs_dir)
            rows.append(row)
            print(f"scene {plan['scene_seed']} {plan['category']} {plan['material']}: {row['state']}"
                  f" success={row['success']} ADD={row.get('add_m')} ({row['cycle_time_s']} s)", file=sys.stderr)
    summary = summarise(rows)
    completed = [r for r in rows if r["state"] == "complete"]
    out = {
        "benchmark": "pipeline",
        "protocol": {"seed": args.seed, "stack": args.stack, "config": str(args.config or shipped_path("sim")),
                     "success_rule": "ADD < 0.1 x the target's diameter (truth -> estimate surface distance); "
                                     "held or stopped cycles count as failures",
                     "cycle_time": "wall time of the whole run_cycle call",
                     "medians": "ADD, ADI, scale error and times over the completed cycles; success over all"},
        "summary": summary,
        "by_material": {m: summarise(sel) for m in MATERIALS if (sel := [r for r in rows if r["material"] == m])},
        "completed": len(completed),
        "held_or_stopped": {r["state"]: sum(x["state"] == r["state"] for x in rows) for r in rows
                            if r["state"] != "complete"},
        "time_median_all_scenes_s": {"cycle": _median(rows, "cycle_time_s"), "sim": _median(rows, "sim_time_s")},
        "success_adi_rate": round(sum(bool(r.get("success_adi")) for r in rows) / len(rows), 3),
        "ambiguity_rounds_total": sum((r.get("ambiguity") or {}).get("rounds", 0) for r in rows),
        "targets": TARGETS,
        "met": {"success_rate": summary["success_rate"] >= TARGETS["success_rate_min"],
                "add_median": summary["add_median_m"] is not None
                and summary["add_median_m"] <= TARGETS["add_median_max_m"],
                "cycle_time_median": summary["cycle_time_median_s"] is not None
                and summary["cycle_time_median_s"] <= TARGETS["cycle_time_median_max_s"]},
        "scenes": [{k: v for k, v in r.items() if k != "run_dir" or args.keep_runs} for r in rows],
    }
    text = json.dumps(out, indent=1, default=_jsonable)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(text + "\n")
    print(text)
    return 0


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


if __name__ == "__main__":
    raise SystemExit(main())
