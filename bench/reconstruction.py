"""Reconstruction benchmark (issue 16): held-out category instances, partial inputs -> dense.

Protocol: for every category, ``--instances`` instances from the ``bench`` split
(instance seeds derived from (--seed, split, category, index); training used the
``train`` split, so they are never training instances), each upright at a random
yaw and table position, observed at the seed's budgets: 3 camera views + 5
touches (``visuo_tactile``, an opaque target), 20 touches only
(``touch_only``, a transparent target) and, beyond the seed's budgets, 1 view + 5
touches (``one_view``: a few hundred camera points on one side), the generator of
``sim_fakes/reconstruction/data.py``. Each input goes through ``reconstruct``
with the shipped checkpoint (or --checkpoint).

Chamfer distance (CD), the same definition for the reconstruction and for the
raw input: plain Euclidean nearest-neighbour distances to 8192 ground-truth
surface samples drawn independently of the observed ones, mean of the two
directions ``(acc + comp) / 2`` (acc: cloud -> truth, comp: truth -> cloud), in
cm, world frame. ``infer_ms`` is the wall time of the whole ``reconstruct`` call
(normalisation, resampling, forward pass) on one torch thread, after one warm-up
call; the input's CD is dominated by its completeness term (the unseen side).

Run: ``cell bench reconstruction --json FILE [--instances N] [--seed S] [--figures DIR]``.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from core.transforms import apply
from perception.metrics import chamfer_directions

# (views, touches): the seed's budgets, plus one view (a few hundred points on one side)
MODES = {"visuo_tactile": (3, 5), "touch_only": (0, 20), "one_view": (1, 5)}
TRUTH_POINTS = 8192
TARGETS_CM = {"visuo_tactile": 1.0, "touch_only": 1.5}
TARGET_REDUCTION = 0.40
TARGET_INFER_MS = 50.0


def parse_args(argv):
    p = argparse.ArgumentParser(prog="cell bench reconstruction", description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, type=Path)
    p.add_argument("--instances", type=int, default=10, help="held-out instances per category and mode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped checkpoint")
    p.add_argument("--categories", default="all", help="'all' or a comma list")
    p.add_argument("--figures", type=Path, default=None,
                   help="folder for one PNG per category (input, reconstruction, truth)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads for inference")
    return p.parse_args(argv)


def run_one(category, mode, index, seed, checkpoint) -> dict:
    """One held-out instance under one budget: CDs (cm) of input and reconstruction, time."""
    from perception.reconstruction import reconstruct
    from sim_fakes.reconstruction import Budget, make_instance_and_truth, sample
    from sim_fakes.world import CATEGORIES

    inst, truth = make_instance_and_truth(seed, "bench", category, index, truth_points=TRUTH_POINTS)
    rng = np.random.default_rng([seed, 31337, CATEGORIES.index(category), list(MODES).index(mode), index])
    obs = sample(inst, Budget(*MODES[mode]), rng, truth_points=16)
    truth_world = apply(obs.T_world_object, truth)
    t0 = time.perf_counter()
    rec = reconstruct(obs.input_world, category, checkpoint=checkpoint, seed=index)
    infer_ms = (time.perf_counter() - t0) * 1000.0
    acc, comp = chamfer_directions(rec.points_world, truth_world)
    in_acc, in_comp = chamfer_directions(obs.input_world, truth_world)
    return {"category": category, "mode": mode, "index": index, "input_points": len(obs.input_world),
            "cd_cm": 50.0 * (acc + comp), "acc_cm": 100.0 * acc, "comp_cm": 100.0 * comp,
            "cd_input_cm": 50.0 * (in_acc + in_comp), "input_acc_cm": 100.0 * in_acc,
            "input_comp_cm": 100.0 * in_comp, "infer_ms": infer_ms,
            "_clouds": (obs.input_world, rec.points_world, truth_world)}


def summarise(rows) -> dict:
    """The four figures of the issue over ``rows``."""
    cd = np.array([r["cd_cm"] for r in rows])
    return {"cd_cm": float(cd.mean()), "cd_std_cm": float(cd.std()),
            "cd_input_cm": float(np.mean([r["cd_input_cm"] for r in rows])),
            "infer_ms": float(np.mean([r["infer_ms"] for r in rows]))}


def details(rows) -> dict:
    d = {k: float(np.mean([r[k] for r in rows])) for k in
         ("acc_cm", "comp_cm", "input_acc_cm", "input_comp_cm", "input_points")}
    s = summarise(rows)
    d["reduction"] = 1.0 - s["cd_cm"] / s["cd_input_cm"]
    d["infer_ms_p95"] = float(np.percentile([r["infer_ms"] for r in rows], 95))
    d["n"] = len(rows)
    return d


def by_category(rows, categories) -> dict:
    out = {c: summarise([r for r in rows if r["category"] == c]) for c in categories}
    out["all"] = summarise(rows)
    return out


def targets(summaries: dict) -> dict:
    out = {}
    for mode, limit in TARGETS_CM.items():
        a = summaries[mode]["all"]
        out[f"{mode}_cd_below_{limit}cm"] = {"value": a["cd_cm"], "met": a["cd_cm"] < limit}
        red = 1.0 - a["cd_cm"] / a["cd_input_cm"]
        out[f"{mode}_cd_reduction_at_least_40pct"] = {"value": red, "met": red >= TARGET_REDUCTION}
        out[f"{mode}_infer_below_50ms"] = {"value": a["infer_ms"], "met": a["infer_ms"] < TARGET_INFER_MS}
    return out


def main(argv) -> int:
    import torch

    from perception.reconstruction.api import load_model
    from sim_fakes.world import CATEGORIES

    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    categories = CATEGORIES if args.categories == "all" else tuple(args.categories.split(","))
    _, meta = load_model(args.checkpoint)
    start = time.perf_counter()
    run_one(categories[0], "visuo_tactile", 0, args.seed, args.checkpoint)  # warm-up, not timed
    rows = [run_one(c, m, i, args.seed, args.checkpoint)
            for c in categories for m in MODES for i in range(args.instances)]
    if args.figures:
        from bench._reconstruction_figures import save_figures

        save_figures(rows, args.figures)
    clean = [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
    summaries = {m: by_category([r for r in clean if r["mode"] == m], categories) for m in MODES}
    report = {
        "protocol": {"instances": args.instances, "seed": args.seed, "categories": list(categories),
                     "modes": {m: {"views": v, "touches": t} for m, (v, t) in MODES.items()},
                     "truth_points": TRUTH_POINTS, "threads": args.threads,
                     "checkpoint": str(args.checkpoint or "shipped"),
                     "checkpoint_val_cd_cm": meta.get("val_cd_cm"), "train_seed": meta.get("seed"),
                     "cd_definition": "mean of both directions, plain distances, cm",
                     "wall_s": time.perf_counter() - start},
        "summary": summaries["visuo_tactile"],
        "summary_touch_only": summaries["touch_only"],
        "summary_one_view": summaries["one_view"],
        "details": {m: {c: details([r for r in clean if r["mode"] == m and (c == "all" or r["category"] == c)])
                        for c in (*categories, "all")} for m in MODES},
        "targets": targets(summaries),
        "rows": clean,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1))
    print(json.dumps({k: report[k] for k in ("summary", "summary_touch_only", "summary_one_view", "targets")},
                     indent=1))
    return 0
