"""The simulated cycle's estimate against the world's ground truth: for the report and the
pipeline benchmark only (the phases never see it).

The estimate is the reconstructed model posed and scaled by S-TIQF in the world frame
(``model_world.npy`` of the cycle's final estimate: ``estimate``, or ``estimate.rN`` after
ambiguity rounds). With an unknown object there is no shared model frame to compute ADD in,
so the scores are between surfaces, in metres:
- ``adi_m``: mean distance from the true surface to the nearest estimated point and back,
  averaged (ADI with the two clouds' own samples: the symmetric Chamfer mean);
- ``add_m``: mean distance from the true surface to the estimate's (truth -> estimate only,
  which misses the extra estimated surface, so it reads lower);
- ``success``: ``add_m`` below a tenth of the target's diameter (the issue's rule);
  ``success_adi`` the same with ``adi_m`` (stricter: an estimate that is too big fails it);
- ``scale_error``: per world axis, the estimate's extent over the truth's minus one (extents
  between the 2nd and 98th percentiles, so a stray point does not set them), and its largest
  magnitude ``scale_error_max``.
The true surface samples go to ``truth_surface.npy`` in the run directory for the report's
figure (simulation only: the real cell has no such file).
"""

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from controller.phases.rounds import final_estimate

TRUTH_SAMPLES = 4000
SUCCESS_FRACTION = 0.1
TRUTH_SURFACE = "truth_surface.npy"


def truth_report(oracle, results: dict, run_dir: Path) -> dict:
    from controller.supervisor.run_record import atomic_write
    from sim_fakes.world import sample_surface

    run_dir = Path(run_dir)
    target = oracle.world.target
    truth, _ = sample_surface(target.world_parts(), TRUTH_SAMPLES, np.random.default_rng(0))
    _save(atomic_write, run_dir / TRUTH_SURFACE, truth)
    diameter = float(np.linalg.norm(truth.max(axis=0) - truth.min(axis=0)))
    out = {"target": target.name, "category": target.shape.category, "material": target.material,
           "diameter_m": round(diameter, 4)}
    estimate = final_estimate(results)
    model_file = run_dir / "phases" / str(estimate) / "model_world.npy"
    if estimate is not None and model_file.is_file():
        posed = np.load(model_file)
        out |= {"estimate_phase": estimate, **surface_scores(posed, truth, diameter)}
        scale = results[estimate].get("scale")
        if scale is not None:
            out["scale_estimate"] = scale
    explored = sorted((p for p in (run_dir / "phases").glob("explore*") if (p / "cloud.npy").is_file()),
                      key=lambda p: (len(p.name), p.name))
    if explored:
        observed = np.load(explored[-1] / "cloud.npy")
        if len(observed):
            out["observed_surface_error_m"] = round(float(cKDTree(truth).query(observed)[0].mean()), 5)
            out["observed_coverage"] = round(float((cKDTree(observed).query(truth)[0] < 0.005).mean()), 4)
    return out


def surface_scores(posed: np.ndarray, truth: np.ndarray, diameter: float) -> dict:
    """ADI, ADD, success and scale error of a posed estimate (N,3) against true surface samples (M,3), m."""
    to_estimate = cKDTree(posed).query(truth)[0]
    to_truth = cKDTree(truth).query(posed)[0]
    adi, add = 0.5 * float(to_estimate.mean() + to_truth.mean()), float(to_estimate.mean())
    extent = lambda p: np.diff(np.percentile(p, [2, 98], axis=0), axis=0)[0]  # noqa: E731
    scale_error = extent(posed) / np.maximum(extent(truth), 1e-9) - 1.0
    return {"adi_m": round(adi, 5), "add_m": round(add, 5), "success": add < SUCCESS_FRACTION * diameter,
            "success_adi": adi < SUCCESS_FRACTION * diameter, "scale_error": np.round(scale_error, 4),
            "scale_error_max": round(float(np.abs(scale_error).max()), 4)}


def _save(atomic_write, path: Path, points: np.ndarray) -> None:
    import io

    buf = io.BytesIO()
    np.save(buf, points, allow_pickle=False)
    atomic_write(path, buf.getvalue())
