"""Exploration benchmark (issue 15): surface coverage and Chamfer distance against actions, per strategy.

Each scene seed gives one cluttered scene whose target is explored twice, once
opaque and once transparent (the target's material is set before the run), by
every strategy, each from a freshly built simulated cell so that no strategy
inherits another's arm poses. Figures of merit before any reconstruction:
coverage = share of the true target's surface samples within 5 mm of an observed
point; CD = mean distance (cm) from the observed cloud to the true surface (one
way, observed -> truth). Budgets are the seed's (3 views + 5 touches opaque, 20
touches transparent). After the run the final cloud goes through the shipped
reconstruction network (``reconstruct``, as the reconstruct phase does):
``cd_final_cm`` is the Chamfer distance of the reconstructed model (in the world,
where the network put it) to the truth, the mean of both directions (cm), the
definition of ``bench/reconstruction.py``. For the strategies in ``--pose-for`` the
model is also registered onto the cloud by S-TIQF with scale (as the estimate phase
does) and scored as the cycle's truth report scores it (``controller/assembly/truth.py``:
there is no shared model frame for a true ADD with an unknown object): ``pose_adi_cm``
= mean of truth -> posed model and posed model -> truth nearest distances, ``pose_add_cm``
= truth -> posed model only; ``ambiguous`` = the registration's flag. ``active_pose``
adds touches after the budget while the estimate is ambiguous (``explore_pose``).
The target's segment, material flag, region and box and the other objects' points
come from the oracle (``controller.phases.explore_oracle``).
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from config.loader import load_config, shipped_path
from core.errors import CellError
from controller.phases.explore import budget_for, run_exploration
from controller.phases.explore_actions import sim_exploration_devices
from controller.phases.explore_oracle import ORACLE_USED, oracle_target
from perception.active import STRATEGIES
from sim_fakes.world import CATEGORIES, SimCell, sample_surface

COVERAGE_RADIUS_M = 0.005
TRUTH_SAMPLES = 4000
MATERIALS = ("opaque", "transparent")


def parse_args(argv):
    p = argparse.ArgumentParser(prog="cell bench exploration", description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, type=Path)
    p.add_argument("--objects", type=int, default=6, help="scenes; categories cycle through --categories")
    p.add_argument("--categories", default=",".join(CATEGORIES), help="comma list, cycled over the scenes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--strategies", default=",".join(STRATEGIES))
    p.add_argument("--materials", default=",".join(MATERIALS))
    p.add_argument("--budget-scale", type=float, default=1.0, help="scale the seed's budgets (smoke runs)")
    p.add_argument("--repeats", type=int, default=1, help="runs per scene and strategy (different run seeds)")
    p.add_argument("--pose-for", default="active,vision_only,active_pose",
                   help="strategies whose final cloud is also registered for the pose error ('' for none)")
    p.add_argument("--plot", type=Path, default=None, help="PNG (default: beside the JSON)")
    return p.parse_args(argv)


def scene_config(base, category: str):
    cfg = base.model_copy(deep=True)
    cfg.simulation.target_category = category
    return cfg


def scaled_budget(cfg, transparent: bool, scale: float):
    b = budget_for(cfg, transparent)
    return type(b)(int(round(b.views * scale)), max(1 if b.touches else 0, int(round(b.touches * scale))))


def run_one(cfg, scene_seed: int, material: str, strategy: str, run_seed: int, scale: float,
            pose: bool = False) -> dict:
    cell = SimCell(cfg, scene_seed)
    cell.world.target.material = material
    cell.world.set_pose("target", cell.world.target.T_world_object)  # rebuild the ray-casting scene
    rng = np.random.default_rng(run_seed)
    truth = sample_surface(cell.world.target.world_parts(), TRUTH_SAMPLES, np.random.default_rng(run_seed + 1))[0]
    with cell:
        target = oracle_target(cell, rng)
        budget = scaled_budget(cfg, target.transparent, scale)
        result = run_exploration(sim_exploration_devices(cell), target, strategy=strategy, budget=budget, rng=rng)
    tree = cKDTree(truth)
    curve = []
    for k in range(len(result.steps)):
        pts = result.cloud.up_to(k)
        curve.append(_metrics(tree, truth, pts))
    final = final_estimate(result.cloud.points, target.category, truth, pose, run_seed)
    pose_checks = [{"steps": c.steps, "ambiguous": c.ambiguous, "hypotheses": c.hypotheses,
                    "touch": c.touch, "disagreement_m": c.disagreement_m, "seconds": c.seconds,
                    "reason": c.reason[:160]} for c in result.pose]
    return {"final": final, "pose_checks": pose_checks, "pose_stopped": result.pose_stopped,
            "purposes": [s.purpose for s in result.steps], "contacts": [s.contacted for s in result.steps],"scene_seed": scene_seed, "category": cell.world.target.shape.category, "material": material,
            "strategy": strategy, "actions": len(result.steps), "kinds": [s.kind for s in result.steps],
            "stopped": result.stopped, "curve": curve, "decision_times_s": result.decision_times_s,
            "candidates_s": result.candidates_s, "refused_touches": result.refused_touches, "refused_views": result.refused_views, "views": len(result.views), "touches": len(result.touches),
            "budget": [budget.views, budget.touches]}


def final_estimate(points: np.ndarray, category: str, truth: np.ndarray, pose: bool, seed: int) -> dict:
    """CD (cm) of the reconstructed model and, with ``pose``, the registered estimate's surface errors (cm)."""
    from core.errors import PerceptionError
    from perception.metrics import chamfer_directions
    from perception.reconstruction import reconstruct

    try:
        rec = reconstruct(points, category)
    except PerceptionError as exc:  # too few points: no model, no CD (absent, not faked)
        return {"cd_final_cm": None, "reason": str(exc)}
    out = {"cd_final_cm": 50.0 * sum(chamfer_directions(rec.points_world, truth))}
    if pose:
        from controller.phases.explore_pose import estimate_pose

        t0 = time.perf_counter()
        est = estimate_pose(points, category, seed)
        to_est, to_truth = chamfer_directions(truth, est.posed)
        out |= {"pose_adi_cm": 50.0 * (to_est + to_truth), "pose_add_cm": 100.0 * to_est,
                "ambiguous": bool(est.registration.ambiguous), "hypotheses": len(est.registration.hypotheses),
                "ambiguity_reason": est.registration.ambiguity_reason[:160], "estimate_s": time.perf_counter() - t0}
    return out


def _metrics(tree, truth, pts) -> dict:
    if len(pts) == 0:
        return {"coverage": 0.0, "cd_observed_cm": None}
    covered = cKDTree(pts).query(truth, distance_upper_bound=COVERAGE_RADIUS_M)[0] < COVERAGE_RADIUS_M
    return {"coverage": float(covered.mean()), "cd_observed_cm": float(tree.query(pts)[0].mean() * 100)}


def at_actions(run: dict, n: int) -> dict:
    """The run's metrics after ``n`` actions; a run that stopped earlier keeps its last value."""
    if n == 0 or not run["curve"]:
        return {"coverage": 0.0, "cd_observed_cm": None}
    return run["curve"][min(n, len(run["curve"])) - 1]


def summarise(runs: list[dict], strategies, materials) -> dict:
    summary = {}
    for s in strategies:
        summary[s] = {}
        for m in materials:
            sel = [r for r in runs if r["strategy"] == s and r["material"] == m]
            if not sel:
                continue
            n_max = max(max(sum(r["budget"]), len(r["curve"])) for r in sel)
            finals = [at_actions(r, n_max) for r in sel]
            cds = [f["cd_observed_cm"] for f in finals if f["cd_observed_cm"] is not None]
            curve = [[at_actions(r, n)["coverage"] for r in sel] for n in range(n_max + 1)]
            summary[s][m] = _estimate_summary(sel) | {
                "coverage_final": float(np.mean([f["coverage"] for f in finals])),
                "coverage_final_std": float(np.std([f["coverage"] for f in finals])),
                "cd_observed_final_cm": float(np.mean(cds)) if cds else None,
                "cd_observed_final_std_cm": float(np.std(cds)) if cds else None,
                "actions": float(np.mean([r["actions"] for r in sel])),
                "coverage_by_actions": [float(np.mean(c)) for c in curve],
                "coverage_by_actions_std": [float(np.std(c)) for c in curve],
                "runs": len(sel),
            }
    return summary


def _estimate_summary(sel: list[dict]) -> dict:
    """Means and standard deviations of the final estimate's figures over the runs that have them."""
    out = {}
    for key in ("cd_final_cm", "pose_adi_cm", "pose_add_cm"):
        vals = [r["final"][key] for r in sel if r["final"].get(key) is not None]
        if vals:
            out[key], out[key.replace("_cm", "_std_cm")] = float(np.mean(vals)), float(np.std(vals))
    flags = [r["final"]["ambiguous"] for r in sel if "ambiguous" in r["final"]]
    if flags:
        out["ambiguous_share"] = float(np.mean(flags))
    return out


def main(argv=None) -> int:
    args = parse_args(argv or [])
    strategies = [s for s in args.strategies.split(",") if s]
    materials = [m for m in args.materials.split(",") if m]
    base = load_config(shipped_path("sim"))
    pose_for = {s for s in args.pose_for.split(",") if s}
    runs, held, t0 = [], [], time.perf_counter()
    categories = [c for c in args.categories.split(",") if c]
    unknown = sorted(set(categories) - set(CATEGORIES))
    if unknown:
        raise SystemExit(f"--categories: {unknown} unknown; choose from {', '.join(CATEGORIES)}")
    for k in range(args.objects):
        category, scene_seed = categories[k % len(categories)], args.seed * 1000 + k
        cfg = scene_config(base, category)
        for m in materials:
            for s in strategies:
                for rep in range(args.repeats):
                    try:
                        runs.append(run_one(cfg, scene_seed, m, s, args.seed * 7919 + k + 104729 * rep,
                                            args.budget_scale, pose=s in pose_for))
                    except CellError as exc:  # the cell held (e.g. a protective stop): reported, not averaged
                        held.append({"scene_seed": scene_seed, "category": category, "material": m,
                                     "strategy": s, "repeat": rep, "held": f"{type(exc).__name__}: {exc}"})
    decisions = [t for r in runs for t in r["decision_times_s"]]
    report = {"protocol": {"objects": args.objects, "seed": args.seed, "materials": materials,
                           "categories": categories, "argv": list(argv or []),
                           "coverage_radius_m": COVERAGE_RADIUS_M, "truth_samples": TRUTH_SAMPLES,
                           "budget_scale": args.budget_scale, "oracle_used": list(ORACLE_USED),
                           "repeats": args.repeats, "pose_for": sorted(pose_for),
                           "cd_final_cm": "reconstruct(final cloud) vs truth, mean of both directions (cm)",
                           "pose_adi_cm": "S-TIQF-posed model vs truth, mean of both directions (cm; cycle's truth report)",
                           "pose_add_cm": "truth -> S-TIQF-posed model (cm; cycle's truth report)"},
              "summary": summarise(runs, strategies, materials),
              "decision_time_median_s": float(np.median(decisions)) if decisions else None,
              "decision_time_p90_s": float(np.percentile(decisions, 90)) if decisions else None,
              "candidates_median_s": float(np.median([r["candidates_s"] for r in runs])) if runs else None,
              "wall_s": time.perf_counter() - t0, "held_runs": held, "runs": runs}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1))
    plot(report, args.plot or args.json.with_suffix(".png"))
    print(json.dumps({k: report[k] for k in ("summary", "decision_time_median_s")}, indent=1))
    return 0


def plot(report: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    materials = report["protocol"]["materials"]
    fig, axes = plt.subplots(3, len(materials), figsize=(5.5 * len(materials), 11), squeeze=False)
    for col, m in enumerate(materials):
        bars = []
        for s, per in report["summary"].items():
            if m not in per:
                continue
            y, e = np.array(per[m]["coverage_by_actions"]), np.array(per[m]["coverage_by_actions_std"])
            x = np.arange(len(y))
            axes[0, col].plot(x, y, marker="o", label=s)
            axes[0, col].fill_between(x, y - e, y + e, alpha=0.12)
            runs = [r for r in report["runs"] if r["strategy"] == s and r["material"] == m]
            cd = [np.nanmean([np.nan if at_actions(r, n)["cd_observed_cm"] is None else at_actions(r, n)["cd_observed_cm"]
                              for r in runs]) if n else np.nan for n in x]
            axes[1, col].plot(x, cd, marker="o", label=s)
            bars.append((s, per[m].get("cd_final_cm"), per[m].get("cd_final_std_cm"),
                         per[m].get("pose_adi_cm"), per[m].get("pose_adi_std_cm")))
        axes[0, col].set(title=f"{m} targets", xlabel="actions", ylabel="surface coverage (5 mm)")
        axes[1, col].set(xlabel="actions", ylabel="CD observed -> truth (cm)")
        axes[0, col].legend(fontsize=8)
        xs = np.arange(len(bars))
        nan = lambda v: np.nan if v is None else v  # noqa: E731
        axes[2, col].bar(xs - 0.2, [nan(b[1]) for b in bars], 0.4, yerr=[nan(b[2]) for b in bars],
                         label="CD of the reconstruction")
        axes[2, col].bar(xs + 0.2, [nan(b[3]) for b in bars], 0.4, yerr=[nan(b[4]) for b in bars],
                         label="pose ADI (S-TIQF)")
        axes[2, col].set_xticks(xs, [b[0] for b in bars], fontsize=8)
        axes[2, col].set(ylabel="cm, final cloud")
        axes[2, col].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
