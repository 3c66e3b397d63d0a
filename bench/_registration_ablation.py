"""Where S-TIQF's accuracy comes from (``cell bench registration --ablation``).

Every arm runs the same global search (annealing rounds, screening, choice by
robust cost) on the same trials; only the local refiner differs:
- ``stiqf_paper``: TIQF as the paper describes it: Best-Buddies Pairs on the model
  vertices and the quaternion filter (``surface_projection="none"``);
- ``stiqf``: the cell's default, the paper's filter plus this project's MLS
  surface projection of the matches;
- ``stiqf_svd``: the default with the filter replaced by a Kabsch SVD solve of
  the same matches each iteration (does the filter matter?);
- ``stiqf_paper_svd``: the paper's version with the SVD solve;
- ``sa_icp`` and ``sa_sicp``: the search with point-to-point ICP or sparse ICP
  as the refiner (the paper's SA+ICP and SA+S-ICP).
"""

import numpy as np

from perception.registration.tiqf import TiqfConfig

ARMS = {
    "stiqf_paper": ("stiqf", {"filter_config": TiqfConfig(surface_projection="none")}),
    "stiqf": ("stiqf", {}),
    "stiqf_svd": ("stiqf", {"filter_config": TiqfConfig(rotation_solver="svd")}),
    "stiqf_paper_svd": ("stiqf", {"filter_config": TiqfConfig(surface_projection="none",
                                                               rotation_solver="svd")}),
    "sa_icp": ("sa_icp", {}),
    "sa_sicp": ("sa_sicp", {}),
}
ABLATION_POINTS = (20, 120)


def summarise_arms(rows: list[dict]) -> dict:
    """arm -> str(points) -> ADD/diameter mean, success, rotation error, time."""
    out: dict = {}
    for arm in dict.fromkeys(r["arm"] for r in rows):
        out[arm] = {}
        for n in sorted({r["points"] for r in rows if r["arm"] == arm}):
            sel = [r for r in rows if r["arm"] == arm and r["points"] == n]
            out[arm][str(n)] = {
                "trials": len(sel),
                "add_over_diameter_mean": float(np.mean([r["add_over_diameter"] for r in sel])),
                "add_over_diameter_median": float(np.median([r["add_over_diameter"] for r in sel])),
                "success_rate": float(np.mean([r["success"] for r in sel])),
                "rot_err_deg_median": float(np.median([r["rot_err_deg"] for r in sel])),
                "converged_rate": float(np.mean([r["converged"] for r in sel])),
                "time_median_s": float(np.median([r["time_s"] for r in sel])),
            }
    return out


def run_ablation(models: dict, trials: int, base_seed: int, make_trial, scenario,
                 trial_seed, score, log, points=ABLATION_POINTS) -> tuple[list[dict], dict]:
    """(rows, summary); ``make_trial``/``score`` are the benchmark's own, so the
    ablation's trials are the main run's trials (same seeds) for these sizes."""
    rows = []
    for m_idx, (name, mesh) in enumerate(models.items()):
        for n in points:
            for t in range(trials):
                seed = trial_seed(base_seed, scenario.name, m_idx, n, t)
                trial = make_trial(mesh, n, scenario, np.random.default_rng(seed))
                for arm, (method, options) in ARMS.items():
                    row = score(trial, method, seed, False, **options)
                    row.update(arm=arm, model=name, points=n, trial=t,
                               add_over_diameter=row["add"] / trial.diameter)
                    rows.append(row)
            log(f"ablation  {name:14s} N={n:4d} done")
    return rows, summarise_arms(rows)
