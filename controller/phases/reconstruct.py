"""Phase 3, reconstruct: the explored visuo-tactile cloud completed into a dense model of the
target's category by the shipped network (``perception.reconstruction``). Wiring only.

Writes ``canonical.npy`` (the dense model in the network's normalised canonical frame),
``model_world.npy`` (the same in the world frame, m) and ``canonical.json`` (the transform and
scale that map one to the other).
"""

from core.errors import PerceptionError


class ReconstructPhase:
    name = "reconstruct"

    def __init__(self, category: str | None):
        self.category = category

    def enter(self, ctx) -> None:
        if not self.category:
            raise PerceptionError("reconstruct needs the target's category (the job's `category`); give "
                                  "`cell run --category NAME` with one of the network's categories")

    def run(self, ctx) -> dict:
        from perception.reconstruction import reconstruct

        points = ctx.record.read_array("explore", "cloud.npy")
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
