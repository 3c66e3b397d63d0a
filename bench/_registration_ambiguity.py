"""Calibration cases for the ambiguity flag (``cell bench registration --ambiguity``).

Each case is a scene the flag should or need not distrust: the benchmark's own
(full surface at 20/40/120 points, 1% noise, half views) and the hard ones of
issue 13 (one-sided caps, 5/8/12 points, thin strips, a half view with scale).
A trial is *correct* when ADD < 0.1 diameter (the benchmark's success) and, with
scale, every axis within 10% (a 26%-off axis is a wrong answer whatever the ADD).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.transforms import apply, make_T
from perception import metrics
from perception.registration import register
from perception.sampling import sample_half_space, sample_surface

CAP_FRACTION = 0.15        # one-sided view: the top 15% of the surface (issue 13)
CAP_POINTS = 60
STRIP_POINTS = 9           # issue 13's strip
STRIP_HALF_WIDTH = 0.005   # slab half-width, fraction of the diameter: a touch line
STRIP_HALF_LENGTH = 0.15   # fraction of the diameter either side of the strip's centre:
                           # short, so that it stays close to straight on curved parts
SCALE_TOLERANCE = 0.10     # per-axis relative scale error that still counts as correct
DENSE = 20_000             # surface samples the caps and strips are cut from


@dataclass(frozen=True)
class Case:
    name: str
    points: int
    kind: str = "full"     # full | noise | half | cap | strip
    scale: bool = False


CASES = (Case("full_20", 20), Case("full_40", 40), Case("full_120", 120),
         Case("noise_40", 40, "noise"), Case("half_20", 20, "half"), Case("half_40", 40, "half"),
         Case("cap_60", CAP_POINTS, "cap"), Case("sparse_5", 5), Case("sparse_8", 8),
         Case("sparse_12", 12), Case("strip_9", STRIP_POINTS, "strip"),
         Case("half_scale_40", 40, "half", scale=True))


def case_points(mesh, case: Case, rng: np.random.Generator, diameter: float) -> np.ndarray:
    """(n,3) scene points in the model frame for one case."""
    if case.kind == "half":
        return sample_half_space(mesh, case.points, rng, rng.normal(size=3))
    if case.kind in ("cap", "strip"):
        dense = sample_surface(mesh, DENSE, rng)
        pick = _cap(dense, rng) if case.kind == "cap" else _strip(dense, rng, diameter)
        return dense[rng.choice(pick, case.points, replace=False)]
    points = sample_surface(mesh, case.points, rng)
    if case.kind == "noise":
        points = points + rng.normal(scale=0.01 * diameter, size=points.shape)
    return points


def _cap(dense, rng):
    d = rng.normal(size=3)
    height = (dense - dense.mean(axis=0)) @ (d / np.linalg.norm(d))
    return np.flatnonzero(height >= np.quantile(height, 1.0 - CAP_FRACTION))


def _strip(dense, rng, diameter):
    """Indices of a short, thin band of the surface through a random point."""
    for _ in range(100):
        p0, d = dense[rng.integers(len(dense))], rng.normal(size=3)
        d /= np.linalg.norm(d)
        rel = dense - p0
        band = (np.abs(rel @ d) < STRIP_HALF_WIDTH * diameter) & (
            np.linalg.norm(rel, axis=1) < STRIP_HALF_LENGTH * diameter)
        if band.sum() >= 3 * STRIP_POINTS:
            return np.flatnonzero(band)
    raise RuntimeError("no strip found on this mesh")


def run_case(mesh, model, case: Case, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    diameter = metrics.model_diameter(model)
    points = case_points(mesh, case, rng, diameter)
    scale = rng.uniform(0.7, 1.3, size=3) if case.scale else np.ones(3)
    T = make_T(Rotation.random(random_state=rng.integers(2**32)).as_matrix(),
               rng.uniform(-5.0, 5.0, size=3))
    result = register(model, apply(T, points * scale), estimate_scale=case.scale, seed=seed)
    s_est = result.scale if case.scale else None
    add = metrics.add(result.T, T, model, s_est, scale if case.scale else None)
    scale_err = float(np.max(np.abs(result.scale / scale - 1.0)))
    correct = bool(metrics.is_success(add, diameter)) and (
        not case.scale or scale_err < SCALE_TOLERANCE)
    return {"case": case.name, "correct": correct, "flagged": result.ambiguous,
            "reason": result.ambiguity_reason, "add_over_diameter": add / diameter,
            "scale_err_max": scale_err, "cost": result.cost, "converged": result.converged,
            "hypotheses": len(result.hypotheses), "time_s": result.runtime_s,
            "stability": result.info["stability"], "strip_ratio": result.info["strip_ratio"],
            "rival_ratio": result.info["rival_ratio"]}


def confusion(rows: list[dict]) -> dict:
    """The confusion table and the two rates of issue 13's targets."""
    table = {f"{'correct' if c else 'wrong'}_{'flagged' if f else 'unflagged'}":
             sum(r["correct"] == c and r["flagged"] == f for r in rows)
             for c in (True, False) for f in (True, False)}
    wrong = table["wrong_flagged"] + table["wrong_unflagged"]
    right = table["correct_flagged"] + table["correct_unflagged"]
    cases = {}
    for name in dict.fromkeys(r["case"] for r in rows):
        sel = [r for r in rows if r["case"] == name]
        cases[name] = {"trials": len(sel), "correct": sum(r["correct"] for r in sel),
                       "flagged": sum(r["flagged"] for r in sel),
                       "wrong_unflagged": sum(not r["correct"] and not r["flagged"] for r in sel),
                       "correct_flagged": sum(r["correct"] and r["flagged"] for r in sel)}
    return {"wrong_unflagged_rate": table["wrong_unflagged"] / wrong if wrong else 0.0,
            "correct_flagged_rate": table["correct_flagged"] / right if right else 0.0,
            "table": table, "cases": cases}


def run_ambiguity(models: dict, trials: int, base_seed: int, trial_seed, log,
                  names: list[str] | None = None) -> tuple:
    """(rows, confusion summary) over every model, case (or the ``names``) and trial."""
    unknown = set(names or ()) - {c.name for c in CASES}
    if unknown:
        raise SystemExit(f"unknown ambiguity cases {sorted(unknown)}; "
                         f"choose from {[c.name for c in CASES]}")
    rows = []
    for m_idx, (name, mesh) in enumerate(models.items()):
        for c_idx, case in enumerate(CASES):
            if names and case.name not in names:
                continue
            for t in range(trials):
                seed = trial_seed(base_seed, "ambiguity", m_idx, 1000 + c_idx, t)
                model = sample_surface(mesh, 1024, np.random.default_rng(seed + 1))
                row = run_case(mesh, model, case, seed)
                row.update(model=name, trial=t)
                rows.append(row)
            log(f"ambiguity {name:14s} {case.name:14s} done")
    return rows, confusion(rows)
