"""``cell bench declutter --scenes N [--seed S] [--json FILE]``: the declutter phase on seeded dense clutter.

Per scene (seeds S, S+1, ...; one leaning and one resting object on the target by
default): the phase runs in the simulated cell with the graph policy and, on a
fresh copy of the same scene, with the baseline "largest removable object first"
(Danielczuk et al.). Scoring reads the world's ground truth, and only here:
- the ground-truth graph (footprints and heights from the true meshes) gives the
  minimum number of removals (brute force) and the baseline's symbolic count;
- success: after the run the target has no overlap or proximity edge in the
  ground-truth graph and at least 90 % of its top-view pixels are visible
  (ray-cast against the whole world vs the target alone);
- ``target_disturbed_m``: how far the target's pose moved (translation, m).
``actions_over_minimum`` per scene is (actions - minimum) / max(minimum, 1). Besides the
issue's summary keys (whose ``target_disturbed_max_m`` is over both policies):
``ours_target_disturbed_max_m`` / ``baseline_target_disturbed_max_m``; ``outcomes`` (count per
policy and outcome); ``minimum_mean``; ``first_plan_actions_mean`` (the plan from the
first perceived view); ``baseline_symbolic_actions_mean`` (largest-first on the true
graph); ``plan_on_truth_over_minimum_max`` (our planner on the true graph against the
brute-force minimum: 0 means minimal in every scene).
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from config.loader import load_config, shipped_path
from controller.phases.declutter.devices import sim_devices
from controller.phases.declutter.run import move_to_top_view, run_declutter
from core.polygons import convex_footprint
from core.transforms import apply
from perception.declutter_graph import (GraphObject, blockers, brute_force_minimum, build_graph,
                                        largest_first_removals, plan_removals)
from sim_fakes.world import SimCell, World

VISIBLE_FRACTION = 0.9


def truth_graph(world, config):
    """The declutter graph of the true meshes (scoring only)."""
    objects = []
    for o in world.objects:
        if o.role == "table":
            continue
        verts = np.vstack([apply(o.T_world_object, p.vertices) for p in o.shape.parts])
        objects.append(GraphObject(o.name, convex_footprint(verts[:, :2]), float(verts[:, 2].max()),
                                   o.role == "target"))
    return build_graph(objects, config.declutter)


def visible_fraction(cell) -> float:
    """Share of the target's top-view pixels in which it is the first surface hit (ray-cast truth)."""
    _, truth = cell.camera.render(cell.T_world_camera())
    tid = truth.object_names.index("target") + 1
    seen = int(np.count_nonzero(truth.instance == tid))
    alone = cell.camera.world
    try:
        cell.camera.world = World([cell.world.target])
        _, only = cell.camera.render(cell.T_world_camera())
    finally:
        cell.camera.world = alone
    total = int(np.count_nonzero(only.instance == 1))
    return seen / total if total else 0.0


def run_scene(config, seed: int, policy: str, out_dir: Path) -> dict:
    cell = SimCell(config, seed)
    with cell:
        T_target = cell.world.target.T_world_object.copy()
        t0 = time.monotonic()
        result = run_declutter(sim_devices(cell, config), config, out_dir, policy=policy)
        wall = time.monotonic() - t0
        move_to_top_view(sim_devices(cell, config), config)
        after = truth_graph(cell.world, config)
        visible = visible_fraction(cell)
        disturbed = float(np.linalg.norm(cell.world.target.T_world_object[:3, 3] - T_target[:3, 3]))
    free = not blockers(after)
    return {"outcome": result.outcome.value, "actions": len(result.actions), "success": bool(free and visible >= VISIBLE_FRACTION),
            "truth_blockers_after": sorted(blockers(after)), "visible_fraction": round(visible, 3),
            "target_disturbed_m": disturbed, "wall_s": round(wall, 3), "first_plan": len(result.first_plan)}


def bench_scene(config, seed: int, out_root: Path) -> dict:
    cell = SimCell(config, seed)
    gt = truth_graph(cell.world, config)
    minimum = brute_force_minimum(gt)
    row = {"seed": seed, "objects": len(cell.world.objects) - 1, "minimum": minimum,
           "plan_on_truth": len(plan_removals(gt)), "baseline_symbolic": len(largest_first_removals(gt)),
           "ours": run_scene(config, seed, "graph", out_root / f"seed{seed}_graph"),
           "baseline": run_scene(config, seed, "largest_first", out_root / f"seed{seed}_baseline")}
    m = max(minimum or 0, 1)
    row["ours"]["actions_over_minimum"] = (row["ours"]["actions"] - (minimum or 0)) / m
    return row


def summarise(rows: list[dict]) -> dict:
    mean = lambda key, who="ours": float(np.mean([r[who][key] for r in rows]))  # noqa: E731
    return {"scenes": len(rows), "success_rate": mean("success"), "actions_mean": mean("actions"),
            "actions_over_minimum_mean": mean("actions_over_minimum"),
            "baseline_actions_mean": mean("actions", "baseline"), "baseline_success_rate": mean("success", "baseline"),
            "target_disturbed_max_m": float(max(max(r[w]["target_disturbed_m"] for w in ("ours", "baseline"))
                                                for r in rows)),
            "time_mean_s": mean("wall_s"),
            "ours_target_disturbed_max_m": float(max(r["ours"]["target_disturbed_m"] for r in rows)),
            "baseline_target_disturbed_max_m": float(max(r["baseline"]["target_disturbed_m"] for r in rows)),
            "outcomes": {w: {o: sum(r[w]["outcome"] == o for r in rows) for o in sorted({r[w]["outcome"] for r in rows})}
                         for w in ("ours", "baseline")},
            "minimum_mean": float(np.mean([r["minimum"] or 0 for r in rows])),
            "first_plan_actions_mean": mean("first_plan"),
            "plan_on_truth_over_minimum_max": float(max(r["plan_on_truth"] - (r["minimum"] or 0) for r in rows)),
            "baseline_symbolic_actions_mean": float(np.mean([r["baseline_symbolic"] for r in rows]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="cell bench declutter", description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="write the full result here")
    ap.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    ap.add_argument("--budget", type=int, default=None, help="override declutter.action_budget")
    ap.add_argument("--out", default=None, help="keep each run's directory here (default: a temporary one)")
    args = ap.parse_args(argv)
    if args.scenes < 1 or args.seed < 0:
        print(f"--scenes {args.scenes} / --seed {args.seed}: give at least one scene and a seed >= 0", file=sys.stderr)
        return 2
    config = load_config(args.config or shipped_path("sim"))
    if args.budget is not None:
        config.declutter.action_budget = args.budget
    with tempfile.TemporaryDirectory() as tmp:
        out_root = Path(args.out or tmp)
        rows = [bench_scene(config, args.seed + k, out_root) for k in range(args.scenes)]
    report = {"summary": summarise(rows), "scenes": rows, "budget": config.declutter.action_budget}
    text = json.dumps(report, indent=1)
    if args.json:
        Path(args.json).write_text(text)
    print(json.dumps(report["summary"], indent=1))
    return 0
