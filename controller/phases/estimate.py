"""Phase 4, estimate: S-TIQF registers the reconstructed dense model onto the observed
visuo-tactile cloud, 6-DoF pose and per-axis scale (``perception.registration``). Wiring only.

The model is the reconstruction in its canonical frame, in metres; the registration's ``T``
is then ``T_world_model`` and ``scale`` its per-axis scale. Writes ``pose.json`` (pose, scale,
cost, the ambiguity flag and reason, the hypotheses with their poses) and ``model_world.npy``
(the posed, scaled model, m). An ambiguous estimate sends the cycle back to explore for
touches that separate its hypotheses (``controller.phases.rounds``); in such a round the
phase is ``estimate.rN`` and reads the round's cloud and reconstruction.
"""

import numpy as np

from controller.phases.rounds import round_name, skipped
from perception.registration import register


class EstimatePhase:
    def __init__(self, seed: int = 0, round_: int = 0):
        self.seed, self.round = seed, round_
        self.name = round_name("estimate", round_)
        self.cloud_from, self.model_from = round_name("explore", round_), round_name("reconstruct", round_)

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        model_from = ctx.results.get(self.model_from) or {}
        if skipped(model_from):
            return {"skipped": True, "reason": f"{self.model_from} was skipped ({model_from.get('reason', '')})"}
        scene = ctx.record.read_array(self.cloud_from, "cloud.npy")
        model = model_in_metres(ctx.record, self.model_from)
        reg = register(model, scene, "stiqf", estimate_scale=True, seed=self.seed)
        posed = (reg.T[:3, :3] @ (model * reg.scale).T).T + reg.T[:3, 3]
        ctx.record.write_array(self.name, "model_world.npy", posed)
        pose = {"T_world_model": reg.T, "scale": reg.scale, "cost": reg.cost, "converged": reg.converged,
                "ambiguous": reg.ambiguous, "ambiguity_reason": reg.ambiguity_reason,
                "hypotheses": [{"T_world_model": h.T, "cost": h.cost, "inlier_ratio": h.inlier_ratio,
                                "scale": h.scale, "rotation_from_best_deg": h.rotation_from_best_deg,
                                "translation_from_best_m": h.translation_from_best} for h in reg.hypotheses]}
        ctx.record.write_json(self.name, "pose.json", pose)
        return {"scale": np.round(reg.scale, 4), "cost": round(float(reg.cost), 6), "ambiguous": reg.ambiguous,
                "ambiguity_reason": reg.ambiguity_reason, "hypotheses": len(reg.hypotheses),
                "scene_points": len(scene), "runtime_s": round(reg.runtime_s, 3)}

    def exit(self, ctx) -> None:
        pass


def model_in_metres(record, reconstruct_phase: str) -> np.ndarray:
    """The reconstruction's dense model in its canonical orientation, scaled to metres (model frame)."""
    canonical = record.read_array(reconstruct_phase, "canonical.npy")
    frame = record.read_json(reconstruct_phase, "canonical.json")
    return canonical * float(frame["scale_m"])
