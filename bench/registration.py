"""Registration benchmark on the Stanford models (issue 3): S-TIQF against baselines.

Protocol (the seed paper's): per trial the model is 1024 points and the scene N
points, each drawn uniformly and independently from the mesh surface after the
mesh is normalised into the [-1, 1]^3 cube; the scene is then moved by a random
pose (position uniform in [-5, 5]^3, rotation uniform over SO(3)), the same for
every method. Errors are in normalised units. Variants add 1% (of the diameter)
Gaussian noise, replace 10% of the scene by outliers, keep one half-space only
(partial view), or scale the scene per axis by factors in [0.7, 1.3] (S-TIQF with
``estimate_scale=True``).

Run: ``cell bench registration --json FILE`` or, before the CLI exists,
``python -c "import sys, bench.registration as b; sys.exit(b.main(sys.argv[1:]))" --json FILE``.
"""

import argparse
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from bench._registration_ablation import ABLATION_POINTS, run_ablation
from bench._registration_ambiguity import run_ambiguity
from core.transforms import apply, make_T
from perception import metrics
from perception.registration import METHOD_NAMES, register
from perception.sampling import (
    TriangleMesh,
    load_mesh,
    normalise_to_cube,
    sample_half_space,
    sample_surface,
)

MODEL_POINTS = 1024        # the paper's dense model size
POSITION_RANGE = 5.0       # initial position uniform in [-5, 5] per axis
VARIANT_NOISE = 0.01       # Gaussian sigma as a fraction of the model diameter
VARIANT_OUTLIERS = 0.10    # fraction of scene points replaced by outliers
OUTLIER_BOX_MARGIN = 0.2   # outliers uniform in the model's box grown by 20%
SCALE_RANGE = (0.7, 1.3)   # per-axis scale factors of the scale variant
MESH_SUFFIXES = (".ply", ".obj", ".stl", ".off")
VARIANTS = ("noise", "outliers", "partial", "scale")


@dataclass
class Scenario:
    """What a trial's scene looks like (the main run or one variant)."""

    name: str
    noise: float = 0.0       # fraction of the diameter
    outliers: float = 0.0    # fraction of scene points
    partial: bool = False
    scale: bool = False


@dataclass
class Trial:
    model: np.ndarray        # (1024,3) normalised model frame
    scene: np.ndarray        # (N,3) scene frame
    T_true: np.ndarray       # T_scene_model
    scale_true: np.ndarray   # per-axis factors applied to the model (ones if none)
    diameter: float


def default_models_dir() -> Path:
    """$CELL_SHARED_DATA/stanford if set, else ../shared/data/stanford beside the repo."""
    shared = os.environ.get("CELL_SHARED_DATA")
    if shared:
        return Path(shared) / "stanford"
    return Path(__file__).resolve().parents[1].parent / "shared" / "data" / "stanford"


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="cell bench registration", description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, type=Path, help="where to write the results")
    p.add_argument("--models", type=Path, default=None, help="folder of mesh files")
    p.add_argument("--points", default="20,40,80,120", help="scene sizes, comma separated")
    p.add_argument("--trials", type=int, default=10, help="trials per model and point count")
    p.add_argument("--noise", type=float, default=0.0,
                   help="main run: Gaussian noise sigma as a fraction of the diameter")
    p.add_argument("--outliers", type=float, default=0.0,
                   help="main run: fraction of scene points replaced by outliers")
    p.add_argument("--methods", default=",".join(METHOD_NAMES),
                   help=f"comma separated, from {','.join(METHOD_NAMES)}")
    p.add_argument("--variants", default="noise,outliers,partial,scale",
                   help="harder variants to run as well (comma separated, or 'none')")
    p.add_argument("--variant-trials", type=int, default=None,
                   help="trials per model and point count in the variants (default trials/3)")
    p.add_argument("--variant-points", default=None,
                   help="point counts for the variants (default: --points)")
    p.add_argument("--plot", type=Path, default=None, help="PNG path (default: JSON path .png)")
    p.add_argument("--seed", type=int, default=0, help="base seed of every trial")
    p.add_argument("--skip-main", action="store_true",
                   help="skip the main run (e.g. to run only --ambiguity or --ablation)")
    p.add_argument("--ambiguity", action="store_true",
                   help="calibrate the ambiguity flag: confusion table in summary['ambiguity']")
    p.add_argument("--ambiguity-trials", type=int, default=4,
                   help="trials per model and calibration case")
    p.add_argument("--ambiguity-cases", default=None,
                   help="comma separated subset of the calibration cases (default: all)")
    p.add_argument("--ablation", action="store_true",
                   help="paper S-TIQF / +projection / SVD step / SA+ICP / SA+S-ICP, "
                        "in summary['ablation']")
    p.add_argument("--ablation-trials", type=int, default=4,
                   help="trials per model and point count in the ablation")
    p.add_argument("--ablation-points", default=",".join(map(str, ABLATION_POINTS)),
                   help="point counts of the ablation")
    p.add_argument("--all-cores", action="store_true",
                   help="do not pin the process to one core (timings then are not one-core)")
    return p.parse_args(argv)


def load_models(folder: Path) -> dict[str, TriangleMesh]:
    files = sorted(f for f in folder.iterdir() if f.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise SystemExit(f"no mesh files in {folder}; pass --models DIR or set CELL_SHARED_DATA")
    return {f.stem: normalise_to_cube(load_mesh(f)) for f in files}


def make_trial(mesh: TriangleMesh, n: int, scenario: Scenario,
               rng: np.random.Generator) -> Trial:
    """One model/scene pair with its ground-truth pose (see the module docstring)."""
    model = sample_surface(mesh, MODEL_POINTS, rng)
    diameter = metrics.model_diameter(model)
    if scenario.partial:
        points = sample_half_space(mesh, n, rng, rng.normal(size=3))
    else:
        points = sample_surface(mesh, n, rng)
    scale = rng.uniform(*SCALE_RANGE, size=3) if scenario.scale else np.ones(3)
    points = points * scale
    if scenario.noise:
        points = points + rng.normal(scale=scenario.noise * diameter, size=points.shape)
    if scenario.outliers:
        points = _with_outliers(points, model * scale, scenario.outliers, rng)
    T = make_T(Rotation.random(random_state=rng.integers(2**32)).as_matrix(),
               rng.uniform(-POSITION_RANGE, POSITION_RANGE, size=3))
    return Trial(model, apply(T, points), T, scale, diameter)


def _with_outliers(points, model, fraction, rng):
    """Replace a fraction of the points by uniform points in the grown model box."""
    k = int(round(fraction * len(points)))
    lo, hi = model.min(axis=0), model.max(axis=0)
    pad = OUTLIER_BOX_MARGIN * (hi - lo)
    out = points.copy()
    out[rng.choice(len(points), k, replace=False)] = rng.uniform(lo - pad, hi + pad, (k, 3))
    return out


def evaluate(trial: Trial, method: str, seed: int, estimate_scale: bool, **options) -> dict:
    """Run one method (``options`` go to ``register``) on one trial and score it."""
    result = register(trial.model, trial.scene, method, estimate_scale=estimate_scale,
                      seed=seed, **options)
    scale_est = result.scale if estimate_scale else None
    scale_true = trial.scale_true if estimate_scale else None
    add = metrics.add(result.T, trial.T_true, trial.model, scale_est, scale_true)
    row = {
        "add": add,
        "adi": metrics.adi(result.T, trial.T_true, trial.model, scale_est, scale_true),
        "rot_err_deg": metrics.rotation_error_deg(result.T, trial.T_true),
        "trans_err": metrics.translation_error(result.T, trial.T_true),
        "success": metrics.is_success(add, trial.diameter),
        "time_s": result.runtime_s,
        "cost": result.cost,
        "converged": result.converged,
        "ambiguous": result.ambiguous,
    }
    if estimate_scale:
        row["scale_err"] = (np.abs(result.scale / trial.scale_true - 1.0)).tolist()
    return row


def run_scenario(models, scenario: Scenario, methods, points, trials, base_seed, log) -> list[dict]:
    rows = []
    for m_idx, (name, mesh) in enumerate(models.items()):
        for n in points:
            for trial_idx in range(trials):
                seed = _trial_seed(base_seed, scenario.name, m_idx, n, trial_idx)
                trial = make_trial(mesh, n, scenario, np.random.default_rng(seed))
                for method in methods:
                    row = evaluate(trial, method, seed, scenario.scale)
                    row.update(method=method, model=name, points=n, trial=trial_idx,
                               variant=scenario.name)
                    rows.append(row)
            log(f"{scenario.name:9s} {name:14s} N={n:4d} done")
    return rows


def _trial_seed(base, scenario, model_idx, n, trial) -> int:
    """Same seed (so same scene and pose) for every method; distinct per trial."""
    tag = sum(ord(c) * 31**i for i, c in enumerate(scenario)) % 100_003
    return int(np.random.SeedSequence([base, tag, model_idx, n, trial]).generate_state(1)[0])


def summarise(rows: list[dict]) -> dict:
    """method -> str(points) -> the five summary figures."""
    out: dict = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        out[method] = {}
        for n in sorted({r["points"] for r in rows if r["method"] == method}):
            sel = [r for r in rows if r["method"] == method and r["points"] == n]
            out[method][str(n)] = {
                "add_mean": float(np.mean([r["add"] for r in sel])),
                "adi_mean": float(np.mean([r["adi"] for r in sel])),
                "rot_err_deg_median": float(np.median([r["rot_err_deg"] for r in sel])),
                "success_rate": float(np.mean([r["success"] for r in sel])),
                "time_median_s": float(np.median([r["time_s"] for r in sel])),
            }
    return out


def scale_summary(rows: list[dict]) -> dict:
    """str(points) -> per-axis relative scale error statistics (scale variant)."""
    out = {}
    for n in sorted({r["points"] for r in rows if "scale_err" in r}):
        errs = np.concatenate([r["scale_err"] for r in rows
                               if r["points"] == n and "scale_err" in r])
        out[str(n)] = {"scale_err_mean": float(errs.mean()),
                       "scale_err_median": float(np.median(errs)),
                       "scale_err_p90": float(np.percentile(errs, 90)),
                       "scale_err_max": float(errs.max())}
    return out


def format_table(summary: dict, title: str) -> str:
    lines = [f"## {title}", "",
             "| method | N | ADD mean | ADI mean | rot err median (deg) | success | time median (s) |",
             "|---|---|---|---|---|---|---|"]
    for method, by_n in summary.items():
        for n, s in by_n.items():
            lines.append(f"| {method} | {n} | {s['add_mean']:.4f} | {s['adi_mean']:.4f} | "
                         f"{s['rot_err_deg_median']:.2f} | {s['success_rate']:.1%} | "
                         f"{s['time_median_s']:.3f} |")
    return "\n".join(lines)


def plot_adi(rows: list[dict], path: Path, title: str) -> None:
    """Grouped bars: ADI mean per method per point count, std error bars, log y."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(dict.fromkeys(r["method"] for r in rows))
    points = sorted({r["points"] for r in rows})
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, method in enumerate(methods):
        vals = [[r["adi"] for r in rows if r["method"] == method and r["points"] == n]
                for n in points]
        x = np.arange(len(points)) + (k - (len(methods) - 1) / 2) * width
        mean, std = np.array([np.mean(v) for v in vals]), np.array([np.std(v) for v in vals])
        ax.bar(x, mean, width, yerr=[np.minimum(std, mean * 0.999), std], capsize=2,
               label=method)
    ax.set_xticks(np.arange(len(points)), [str(n) for n in points])
    ax.set_xlabel("scene points")
    ax.set_ylabel("ADI mean (normalised units, log)")
    ax.set_yscale("log")
    ax.set_title(title, pad=28)
    ax.legend(ncol=len(methods), fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0),
              frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pin_to_one_core() -> str:
    """Pin this process (and Open3D/BLAS threads) to one CPU: timings are one-core."""
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return f"pinned to CPU {cpu}"


def _quiet_open3d() -> None:
    """Open3D warns on every sparse scene FPFH cannot match; the rows say it anyway."""
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    cores = "all cores" if args.all_cores else pin_to_one_core()
    _quiet_open3d()
    models = load_models(args.models or default_models_dir())
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = set(methods) - set(METHOD_NAMES)
    if unknown:
        raise SystemExit(f"unknown methods {sorted(unknown)}; choose from {METHOD_NAMES}")
    points = [int(n) for n in args.points.split(",")]
    log = lambda msg: print(msg, flush=True)  # noqa: E731
    start = time.perf_counter()
    main_scenario = Scenario("main", noise=args.noise, outliers=args.outliers)
    rows = [] if args.skip_main else run_scenario(models, main_scenario, methods, points,
                                                  args.trials, args.seed, log)
    variant_rows = _run_variants(args, models, methods, points, log)
    summary = summarise(rows)
    extra_rows = _run_extras(args, models, main_scenario, summary, log)
    variants = {v: summarise(r) for v, r in variant_rows.items()}
    report = {
        "protocol": {"models": list(models), "model_points": MODEL_POINTS, "points": points,
                     "trials": args.trials, "noise": args.noise, "outliers": args.outliers,
                     "methods": methods, "seed": args.seed, "cores": cores,
                     "variant_trials": _variant_trials(args), "wall_s": None},
        "summary": summary,
        "summary_variants": variants,
        "scale": scale_summary(variant_rows.get("scale", [])),
        "rows": rows + [r for v in variant_rows.values() for r in v],
        **extra_rows,
    }
    report["protocol"]["wall_s"] = time.perf_counter() - start
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1))
    plot_path = args.plot or args.json.with_suffix(".png")
    if rows:
        plot_adi(rows, plot_path, f"{len(models)} Stanford models x {args.trials} trials: "
                 "ADI mean +- std per scene size")
        print(format_table({m: v for m, v in summary.items()
                            if m not in ("ambiguity", "ablation")}, "main"))
    _print_extras(summary)
    for name, s in variants.items():
        print()
        print(format_table(s, f"variant: {name}"))
    if report["scale"]:
        print("\nscale variant, per-axis relative error:", json.dumps(report["scale"]))
    print(f"\nwrote {args.json} and {plot_path} in {report['protocol']['wall_s']:.0f} s ({cores})")
    return 0


def _run_extras(args, models, scenario, summary, log) -> dict:
    """The ambiguity calibration and the ablation, when asked; their rows by name."""
    out = {}
    if args.ambiguity:
        cases = args.ambiguity_cases.split(",") if args.ambiguity_cases else None
        out["ambiguity_rows"], summary["ambiguity"] = run_ambiguity(
            models, args.ambiguity_trials, args.seed, _trial_seed, log, cases)
    if args.ablation:
        points = [int(n) for n in args.ablation_points.split(",")]
        out["ablation_rows"], summary["ablation"] = run_ablation(
            models, args.ablation_trials, args.seed, make_trial, scenario, _trial_seed,
            evaluate, log, points)
    return out


def _print_extras(summary: dict) -> None:
    if "ambiguity" in summary:
        a = summary["ambiguity"]
        print(f"\nambiguity: {a['table']}; wrong unflagged {a['wrong_unflagged_rate']:.1%} "
              f"(target <= 5%), correct flagged {a['correct_flagged_rate']:.1%} (target <= 20%)")
        for name, c in a["cases"].items():
            print(f"  {name:14s} {c}")
    if "ablation" in summary:
        print("\n| arm | N | ADD/diameter mean | success | rot err median (deg) | time median (s) |")
        print("|---|---|---|---|---|---|")
        for arm, by_n in summary["ablation"].items():
            for n, c in by_n.items():
                print(f"| {arm} | {n} | {c['add_over_diameter_mean']:.4f} | "
                      f"{c['success_rate']:.0%} | {c['rot_err_deg_median']:.2f} | "
                      f"{c['time_median_s']:.3f} |")


def _variant_trials(args) -> int:
    return args.variant_trials if args.variant_trials is not None else max(1, args.trials // 3)


def _run_variants(args, models, methods, points, log) -> dict[str, list[dict]]:
    names = [] if args.variants.strip() == "none" else [
        v.strip() for v in args.variants.split(",") if v.strip()]
    bad = set(names) - set(VARIANTS)
    if bad:
        raise SystemExit(f"unknown variants {sorted(bad)}; choose from {VARIANTS}")
    v_points = [int(n) for n in args.variant_points.split(",")] if args.variant_points else points
    scenarios = {"noise": Scenario("noise", noise=VARIANT_NOISE),
                 "outliers": Scenario("outliers", outliers=VARIANT_OUTLIERS),
                 "partial": Scenario("partial", partial=True),
                 "scale": Scenario("scale", scale=True)}
    out = {}
    for name in names:
        # only S-TIQF estimates per-axis scale; the other methods are rigid
        v_methods = ["stiqf"] if name == "scale" else methods
        v_methods = [m for m in v_methods if m in methods] or ["stiqf"]
        out[name] = run_scenario(models, scenarios[name], v_methods, v_points,
                                 _variant_trials(args), args.seed, log)
    return out
