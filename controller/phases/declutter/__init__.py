"""Phase 1 of the cycle, declutter: wiring only; the work is ``controller.phases.declutter.run.run_declutter``.

``ctx`` is the supervisor's context: it must give ``devices`` (a ``DeclutterDevices``),
``config`` (the ``CellConfig``) and ``run_dir`` (the run directory); the phase writes
into ``run_dir / "declutter"`` and leaves its result on ``ctx.declutter``.
"""

from pathlib import Path

from controller.phases.declutter.run import DeclutterResult, run_declutter


class DeclutterPhase:
    name = "declutter"

    def enter(self, ctx) -> None:
        self.out_dir = Path(ctx.run_dir) / self.name
        self.out_dir.mkdir(parents=True, exist_ok=True)

    def run(self, ctx) -> dict:
        result: DeclutterResult = run_declutter(ctx.devices, ctx.config, self.out_dir)
        ctx.declutter = result
        return {"phase": self.name, "outcome": result.outcome.value, "next": result.outcome.operator_action,
                "reason": result.reason, "actions": len(result.actions), "out_dir": str(self.out_dir),
                "transparent_target": None if result.transparency is None else result.transparency["transparent"]}

    def exit(self, ctx) -> None:
        pass
