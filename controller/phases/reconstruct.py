"""Phase 3, reconstruct: the explored visuo-tactile cloud completed into a dense model of the
target's category by the shipped network (``perception.reconstruction``). Wiring only.

Writes ``canonical.npy`` (the dense model in the network's normalised canonical frame),
``model_world.npy`` (the same in the world frame, m) and ``canonical.json`` (the transform and
scale that map one to the other). In an ambiguity round (``reconstruct.rN``) it completes that
round's cloud, which holds the earlier one plus the separating touches.
"""

from controller.phases.rounds import round_name, skipped
from core.errors import PerceptionError


class ReconstructPhase:
    def __init__(self, category: str | None, round_: int = 0):
        self.category, self.round = category, round_
        self.name = round_name("reconstruct", round_)
        self.cloud_from = round_name("explore", round_)

    def enter(self, ctx) -> None:
        if not self.category:
            raise PerceptionError("reconstruct needs the target's category (the job's `category`); give "
                                  "`cell run --category NAME` with one of the network's categories")

    def run(self, ctx) -> dict:
        from perception.reconstruction import reconstruct

        if skipped(ctx.results.get(self.cloud_from)):
            return {"skipped": True, "reason": f"{self.cloud_from} was skipped"}
        points = ctx.record.read_array(self.cloud_from, "cloud.npy")
        ctx.checkpoint()
        rec = reconstruct(points, self.category)
        ctx.record.write_array(self.name, "canonical.npy", rec.points)
        ctx.record.write_array(self.name, "model_world.npy", rec.points_world)
        ctx.record.write_json(self.name, "canonical.json", {"T_world_canonical": rec.T_world_canonical,
                                                           "scale_m": rec.scale, "category": rec.category})
        return {"category": rec.category, "points_in": len(points), "points_out": len(rec.points),
                "infer_ms": round(rec.infer_ms, 1)}

    def exit(self, ctx) -> None:
        pass
