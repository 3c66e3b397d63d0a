"""Phase 4, estimate: S-TIQF registers the reconstructed dense model onto the observed
visuo-tactile cloud, 6-DoF pose and per-axis scale (``perception.registration``). Wiring only.

The model is the reconstruction in its canonical frame, in metres; the registration's ``T``
is then ``T_world_model`` and ``scale`` its per-axis scale. Writes ``pose.json`` (pose, scale,
cost, the ambiguity flag and reason, the hypotheses) and ``model_world.npy`` (the posed,
scaled model, m). An ambiguous estimate is recorded as such; the supervisor's report counts it.
"""

import numpy as np

from perception.registration import register


class EstimatePhase:
    name = "estimate"

    def __init__(self, seed: int = 0):
        self.seed = seed

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        scene = ctx.record.read_array("explore", "cloud.npy")
        canonical = ctx.record.read_array("reconstruct", "canonical.npy")
        frame = ctx.record.read_json("reconstruct", "canonical.json")
        model = canonical * float(frame["scale_m"])  # canonical orientation, metres
        reg = register(model, scene, "stiqf", estimate_scale=True, seed=self.seed)
        posed = (reg.T[:3, :3] @ (model * reg.scale).T).T + reg.T[:3, 3]
        ctx.record.write_array(self.name, "model_world.npy", posed)
        pose = {"T_world_model": reg.T, "scale": reg.scale, "cost": reg.cost, "converged": reg.converged,
                "ambiguous": reg.ambiguous, "ambiguity_reason": reg.ambiguity_reason,
                "hypotheses": [{"cost": h.cost, "inlier_ratio": h.inlier_ratio, "scale": h.scale,
                                "rotation_from_best_deg": h.rotation_from_best_deg,
                                "translation_from_best_m": h.translation_from_best} for h in reg.hypotheses]}
        ctx.record.write_json(self.name, "pose.json", pose)
        return {"scale": np.round(reg.scale, 4), "cost": round(float(reg.cost), 6), "ambiguous": reg.ambiguous,
                "ambiguity_reason": reg.ambiguity_reason, "hypotheses": len(reg.hypotheses),
                "runtime_s": round(reg.runtime_s, 3)}

    def exit(self, ctx) -> None:
        pass
