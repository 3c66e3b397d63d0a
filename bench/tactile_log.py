"""Tactile-log benchmark (issue 18) on the synthetic demonstration dataset (sim_fakes.demos).

Per demonstration: the recording is read as ``cell tactile-log`` reads it, the PSO tracker
starts from the first-frame pose, and every frame's types are compared with the point-wise
ground truth, which comes from the script's geometry (docs/tactile_log.md). Precision of
type k = frames x points labelled k that are truly k / all labelled k, pooled over every
demonstration, frame by frame (baseline) and after the single-task assumption (STA);
recall likewise over the truly-k ones. Tracking error: ADD (m) per frame against the
scripted pose. fps: frames per wall-clock second of reading, tracking and labelling
(the target's figure); fps_cpu: frames per CPU second of this process (all its threads),
which says what a quiet machine would give when others load the cores.

Run: ``cell bench tactile-log --json FILE [--seed S] [--data DIR] [--plot PNG]``.
"""

import argparse
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from controller.commands.tactile_log import SURFACE_POINTS, read_first_pose, run_recording
from perception import metrics
from perception.keypoints import load_keypoints
from perception.sampling import load_mesh, sample_surface
from perception.tactile_log import GRASPED, IN, ON, TYPE_NAMES, UNDER, single_task

SCORED = (GRASPED, IN, ON, UNDER)
SEED_TABLE = {"precision_baseline": {"grasped": 0.79, "in": 0.79, "on": 0.57, "under": 0.40, "mean": 0.64},
              "precision_sta": {"grasped": 0.81, "in": 0.88, "on": 0.75, "under": 0.65, "mean": 0.77}}
TARGETS = {"sta_each": 0.85, "sta_mean": 0.90, "add_mean_m": 0.01, "fps": 10.0}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell bench tactile-log", description=__doc__.splitlines()[0])
    p.add_argument("--json", default=None, help="write the full report here")
    p.add_argument("--seed", type=int, default=0, help="dataset seed")
    p.add_argument("--data", default=None, help="dataset directory (generated there if empty; default: a temp dir)")
    p.add_argument("--frames", type=int, default=24, help="frames per demonstration")
    p.add_argument("--demos", default=None, help="comma-separated demonstrations (default: all)")
    p.add_argument("--plot", default=None, help="PNG of the coloured logs (STA) of every demonstration")
    return p


def score(pred: np.ndarray, truth: np.ndarray) -> dict:
    """Counts per scored type: labelled, truly that type, and both."""
    return {TYPE_NAMES[k]: {"pred": int((pred == k).sum()), "true": int((truth == k).sum()),
                            "hit": int(((pred == k) & (truth == k)).sum())} for k in SCORED}


def merge(counts: list[dict]) -> dict:
    return {name: {f: sum(c[name][f] for c in counts) for f in ("pred", "true", "hit")}
            for name in (TYPE_NAMES[k] for k in SCORED)}


def rates(counts: dict, of: str) -> dict:
    """Precision (of="pred") or recall (of="true") per type and their mean (None where undefined)."""
    out = {name: (c["hit"] / c[of] if c[of] else None) for name, c in counts.items()}
    vals = [v for v in out.values() if v is not None]
    out["mean"] = float(np.mean(vals)) if vals else None
    return {k: (None if v is None else round(float(v), 4)) for k, v in out.items()}


def run_demo(path: Path, seed: int) -> dict:
    truth = np.load(path / "truth.npz")
    model, types, poses_true = truth["model_points"], truth["types"], truth["T_camera_object"]
    T_first, gravity = read_first_pose(path / "first_pose.json")
    surface = sample_surface(load_mesh(path / "model.ply"), SURFACE_POINTS, np.random.default_rng(seed))
    run, _ = run_recording(path, model, T_first, gravity, keypoints=load_keypoints(path / "keypoints.json"),
                           seed=seed, surface=surface)
    labels = run.log.labels
    sta, dominant = single_task(labels)
    adds = [metrics.add(T, Tt, model) for T, Tt in zip(run.poses, poses_true)]
    return {"demo": path.name, "frames": len(labels), "dominant": None if dominant is None else TYPE_NAMES[dominant],
            "baseline": score(labels, types), "sta": score(sta, types), "add_m": adds, "seconds": run.seconds, "cpu_seconds": run.cpu_seconds,
            "final_types": run.log.summary_types(sta=True), "model": model}


def summarise(results: list[dict]) -> dict:
    base, sta = merge([r["baseline"] for r in results]), merge([r["sta"] for r in results])
    adds = np.concatenate([r["add_m"] for r in results])
    frames, secs = sum(r["frames"] for r in results), sum(r["seconds"] for r in results)
    cpu = sum(r["cpu_seconds"] for r in results)
    return {"precision_baseline": rates(base, "pred"), "precision_sta": rates(sta, "pred"),
            "recall_sta": rates(sta, "true"), "tracking_add_mean_m": round(float(adds.mean()), 5),
            "tracking_add_max_m": round(float(adds.max()), 5), "fps": round(frames / secs, 2),
            "fps_cpu": round(frames / cpu, 2)}


def targets_met(s: dict) -> dict:
    p = s["precision_sta"]
    each = [p[TYPE_NAMES[k]] for k in SCORED]
    return {"sta_each_ge_0.85": all(v is not None and v >= TARGETS["sta_each"] for v in each),
            "sta_mean_ge_0.90": p["mean"] is not None and p["mean"] >= TARGETS["sta_mean"],
            "add_mean_lt_1cm": s["tracking_add_mean_m"] < TARGETS["add_mean_m"],
            "fps_ge_10": s["fps"] >= TARGETS["fps"]}


def plot(results: list[dict], path: Path) -> None:
    """One 3D view per demonstration of its model points in their STA log colours."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from perception.tactile_log.export import COLOUR_LUT

    fig = plt.figure(figsize=(3.2 * len(results), 3.4))
    for i, r in enumerate(results):
        ax = fig.add_subplot(1, len(results), i + 1, projection="3d")
        m, c = r["model"], COLOUR_LUT[r["final_types"]] / 255.0
        c[r["final_types"] == 0] = (0.8, 0.8, 0.8)  # white points would vanish on white paper
        ax.scatter(m[:, 0], m[:, 1], m[:, 2], c=c, s=3, depthshade=False)
        ax.set_box_aspect(np.ptp(m, axis=0) + 1e-3)
        ax.set_title(r["demo"], fontsize=9)
        ax.set_axis_off()
        ax.view_init(elev=35, azim=-60)
    fig.suptitle("tactile log (STA): green grasped, blue on, yellow in, red under, grey none", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from sim_fakes.demos import generate_dataset

    with tempfile.TemporaryDirectory() as tmp:
        data = Path(args.data) if args.data else Path(tmp)
        names = args.demos.split(",") if args.demos else None
        if not data.is_dir() or not any(data.iterdir()):
            generate_dataset(data, args.seed, names, args.frames)
        dirs = [data / n for n in names] if names else sorted(p for p in data.iterdir() if (p / "truth.npz").is_file())
        results = [run_demo(d, args.seed) for d in dirs]
    summary = summarise(results)
    report = {"seed": args.seed, "frames_per_demo": args.frames, "summary": summary, "targets": targets_met(summary),
              "seed_paper": SEED_TABLE, "load_average": os.getloadavg(), "cpus": os.cpu_count(),
              "demos": [{"demo": r["demo"], "dominant": r["dominant"], "add_mean_m": round(float(np.mean(r["add_m"])), 5),
                         "precision_baseline": rates(r["baseline"], "pred"), "precision_sta": rates(r["sta"], "pred"),
                         "recall_sta": rates(r["sta"], "true")} for r in results]}
    if args.plot:
        plot(results, Path(args.plot))
    text = json.dumps(report, indent=1)
    if args.json:
        Path(args.json).write_text(text)
    print(text)
    return 0
