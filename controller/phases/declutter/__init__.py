"""Phase 1 of the cycle, declutter: wiring only; the work is ``controller.phases.declutter.run.run_declutter``.

The phase frees the target on the assembled cell (``ctx.devices``) and writes its graph, plan
and views into the run directory (``phases/declutter/``). An outcome that leaves nothing to
explore (empty table, no target, a hidden target, a safe hold) holds the cell with the
reason; one that leaves the target reachable but not entirely free (the budget spent, an
object that cannot be removed) is recorded and the cycle goes on with what can be seen.
"""

from controller.phases.declutter.run import DeclutterResult, Outcome, run_declutter
from core.errors import CellError

STOPS_THE_CYCLE = {Outcome.EMPTY_TABLE, Outcome.TARGET_NOT_FOUND, Outcome.TARGET_HIDDEN, Outcome.HELD}


class DeclutterPhase:
    name = "declutter"

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        from controller.phases.devices import declutter_devices

        cell = ctx.devices
        result: DeclutterResult = run_declutter(declutter_devices(cell), cell.config, ctx.record.phase_dir(self.name))
        for action in result.actions:  # recorded after the fact: the closed loop runs inside run_declutter
            ctx.actions[action.kind] = ctx.actions.get(action.kind, 0) + 1
            ctx.emit("action", phase=self.name, action=action.kind, object=action.name, held=action.held)
        if result.outcome in STOPS_THE_CYCLE:
            raise CellError(f"declutter ended {result.outcome.value}: {result.reason} "
                            f"(next: {result.outcome.operator_action})")
        return {"outcome": result.outcome.value, "next": result.outcome.operator_action, "reason": result.reason,
                "declutter_actions": len(result.actions), "views": result.views,
                "transparent_target": None if result.transparency is None else result.transparency["transparent"],
                "figures": ["phases/declutter/graph.png"]}

    def exit(self, ctx) -> None:
        pass
