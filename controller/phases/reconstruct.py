"""Phase 3, reconstruct: the explored visuo-tactile cloud completed into a dense model of the
target's category by the shipped network (``perception.reconstruction``). Wiring only.

Writes ``canonical.npy`` (the dense model in the network's normalised canonical frame),
``model_world.npy`` (the same in the world frame, m) and ``canonical.json`` (the transform and
scale that map one to the other). In an ambiguity round (``reconstruct.rN``) it completes that
round's cloud, which holds the earlier one plus the separating touches.
"""

from controller.phases.rounds import round_name, skipped
from core.errors import CellError, PerceptionError
from perception.reconstruction.api import MIN_INPUT_POINTS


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

        source = ctx.results.get(self.cloud_from) or {}
        if skipped(source):
            return {"skipped": True, "reason": f"{self.cloud_from} was skipped"}
        if self.round and source.get("new_points") == 0:  # the same cloud would give the same model and estimate
            return {"skipped": True, "reason": f"{self.cloud_from} added no point to the cloud"}
        points = ctx.record.read_array(self.cloud_from, "cloud.npy")
        if len(points) < MIN_INPUT_POINTS:
            raise too_few_points(self.cloud_from, len(points), ctx.results.get(self.cloud_from, {}))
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


class ExploredTooLittle(CellError):
    """The explored cloud is too small to reconstruct from. Not retried: a retry would read the
    same recorded cloud; the operator decides (e.g. uncover the target and rerun explore)."""


def too_few_points(phase: str, n: int, summary: dict) -> ExploredTooLittle:
    what = ", ".join(f"{k} {summary[k]}" for k in ("views", "touches", "stopped", "transparent") if k in summary)
    return ExploredTooLittle(f"the explored cloud has {n} points, fewer than the {MIN_INPUT_POINTS} the "
                             f"reconstruction needs ({phase}: {what or 'no summary'}); nothing to reconstruct from. "
                             f"Check the target's region and material in {phase}'s summary and rerun the cycle")
