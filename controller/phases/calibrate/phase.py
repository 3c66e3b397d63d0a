"""Phase 5 in the supervisor's cycle (``supervisor.calibrate: true``): ``run_calibration`` on the cell.

Wiring only. On the real cell the operator confirms that the object is immobilised before the
first touch (``ctx.confirm``); the simulated cell clamps it itself. The report and, when accepted,
the candidate extrinsic go into the run directory (``phases/calibrate/``); the config's calibration
file is changed only by ``cell calibrate`` (a technician's decision, keeping the previous one).
"""

from calibration.report import report_dict
from controller.phases.calibrate.files import write_calibration
from controller.phases.calibrate.run import run_calibration
from controller.phases.devices import exploration_devices

CONFIRM_TIMEOUT_S = 600.0
IMMOBILISED = "the calibration object is immobilised (clamped) on the table; confirm to start touching it"


class CalibratePhase:
    name = "calibrate"

    def __init__(self, seed: int = 0, method: str = "insitu"):
        self.seed, self.method = seed, method

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        cell = ctx.devices
        oracle = getattr(cell, "oracle", None)  # the simulated cell's ground truth: the report only
        confirm = None if oracle is not None else (lambda: ctx.confirm(IMMOBILISED, CONFIRM_TIMEOUT_S))
        result = run_calibration(exploration_devices(cell), method=self.method, seed=self.seed,
                                 colour=getattr(cell, "colour", None), action=ctx.action, before_touching=confirm)
        truth = oracle.T_flange_camera() if oracle is not None and hasattr(oracle, "T_flange_camera") else None
        report = report_dict(result, truth=truth)
        write_calibration(ctx.record.phase_dir(self.name), report, result)
        summary = {"ok": result.ok, "method": result.method, "views": len(result.views),
                   "tactile_points": len(result.tactile), "robot_time_s": round(result.robot_time_s, 1),
                   "problems": result.problems + (result.answer.problems if result.answer is not None else [])}
        for name in ("insitu", "grid"):
            if name in report and "error_vs_truth" in report[name]:
                summary[f"{name}_error_vs_truth"] = report[name]["error_vs_truth"]
        return summary

    def exit(self, ctx) -> None:
        pass
