"""The simulated cycle's estimate against the world's ground truth: for the report and the
pipeline benchmark only (the phases never see it).

The estimate is the reconstructed model posed and scaled by S-TIQF in the world frame
(``phases/estimate/model_world.npy``). With an unknown object there is no shared model frame
to compute ADD in, so the scores are between surfaces, in metres:
- ``adi_m``: mean distance from the true surface to the nearest estimated point and back,
  averaged (ADI with the two clouds' own samples: the symmetric Chamfer mean);
- ``add_m``: mean distance from the true surface to the estimate's (truth -> estimate only,
  which misses the extra estimated surface, so it reads lower);
- ``success``: ``adi_m`` below a tenth of the target's diameter (the pipeline benchmark's rule).
"""

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

TRUTH_SAMPLES = 4000
SUCCESS_FRACTION = 0.1


def truth_report(oracle, results: dict, run_dir: Path) -> dict:
    from sim_fakes.world import sample_surface

    target = oracle.world.target
    truth, _ = sample_surface(target.world_parts(), TRUTH_SAMPLES, np.random.default_rng(0))
    diameter = float(np.linalg.norm(truth.max(axis=0) - truth.min(axis=0)))
    out = {"target": target.name, "category": target.shape.category, "material": target.material,
           "diameter_m": round(diameter, 4)}
    model_file = Path(run_dir) / "phases" / "estimate" / "model_world.npy"
    if model_file.is_file():
        estimate = np.load(model_file)
        to_estimate = cKDTree(estimate).query(truth)[0]
        to_truth = cKDTree(truth).query(estimate)[0]
        adi = 0.5 * float(to_estimate.mean() + to_truth.mean())
        out |= {"adi_m": round(adi, 5), "add_m": round(float(to_estimate.mean()), 5),
                "success": adi < SUCCESS_FRACTION * diameter}
        scale = results.get("estimate", {}).get("scale")
        if scale is not None:
            out["scale_estimate"] = scale
    cloud_file = Path(run_dir) / "phases" / "explore" / "cloud.npy"
    if cloud_file.is_file():
        observed = np.load(cloud_file)
        if len(observed):
            out["observed_surface_error_m"] = round(float(cKDTree(truth).query(observed)[0].mean()), 5)
            out["observed_coverage"] = round(float((cKDTree(observed).query(truth)[0] < 0.005).mean()), 4)
    return out
