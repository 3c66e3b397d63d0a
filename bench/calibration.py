"""Calibration benchmark (issue 17): in situ visuo-tactile against the ChArUco grid (TSAI), same trials.

Each trial is one simulated cell (``controller.phases.calibrate.sim``): one clamped object, a
ChArUco board beside it, the camera's depth model as configured, kinematic noise of 0.3 mm /
0.02 deg on the poses both arms report, and a true camera mount off the configured one by up to
2 cm / 5 deg (drawn per trial). Both methods run on the same cell with the same number of views;
errors are against the simulated true mount. Also: a transparent object (one view, the touches),
and one view with a gross flange-pose error (trial 0's data, that view's pose moved 2 cm / 3 deg).
``cell bench calibration --trials T --seed S --json FILE`` and ``cell calibrate --sim --method both
--trials T --seed S --json FILE`` run the same code.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.insitu import CalibrationView, calibrate_eye_in_hand
from calibration.se3 import exp_se3, pose_error
from config.loader import load_config, shipped_path
from controller.phases.calibrate.run import run_calibration
from controller.phases.calibrate.sim import OBJECTS, START_ERROR, CalibrationSimCell, calibration_config, mount_offset
from controller.phases.devices import exploration_devices

GROSS_OUTLIER = np.array([0.0, np.radians(3.0), 0.0, 0.02, 0.0, 0.0])


def parse_args(argv):
    p = argparse.ArgumentParser(prog="cell bench calibration", description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, type=Path)
    p.add_argument("--trials", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", default="both", choices=("insitu", "grid", "both"))
    p.add_argument("--views", type=int, default=None, help="views per method (default: calibration.views)")
    p.add_argument("--touches", type=int, default=None, help="touches (default: calibration.touches)")
    p.add_argument("--object", default="box", choices=OBJECTS)
    p.add_argument("--config", default=None)
    p.add_argument("--no-extras", action="store_true", help="skip the transparent and gross-outlier rows")
    return p.parse_args(argv)


def run_trial(base, seed: int, args, *, material: str = "opaque", views=None, method=None) -> tuple[dict, object]:
    rng = np.random.default_rng([seed, 1])
    cfg = calibration_config(base, category=args.object, offset=mount_offset(rng, *START_ERROR), material=material)
    cell = CalibrationSimCell(cfg, seed, box=args.object == "box")
    cell.start()
    try:
        t0 = time.perf_counter()
        result = run_calibration(exploration_devices(cell), method=method or args.method, views=views or args.views,
                                 touches=args.touches, seed=seed, colour=cell.colour)
        truth = cell.oracle.T_flange_camera()
    finally:
        cell.close()
    row = {"seed": seed, "start_error": _err(result.T_flange_camera_before, truth), "wall_s": time.perf_counter() - t0,
           "touches": result.touches, "tactile_points": int(len(result.tactile)), "problems": list(result.problems)}
    for name, part, sim_s in (("insitu", result.insitu, result.insitu_robot_time_s),
                              ("grid", result.grid, result.grid_robot_time_s)):
        if part is None:
            continue
        row[name] = {"ok": bool(part.ok), "error": _err(part.T, truth), "sim_time_s": sim_s,
                     "time_s": getattr(part, "runtime_s", 0.0), "problems": list(part.problems)}
        if name == "insitu":
            row[name] |= {"loo_mm": part.loo_spread_mm, "loo_deg": part.loo_spread_deg, "outliers": part.outliers}
        else:
            row[name]["alternatives"] = {m: _err(T, truth) for m, T in part.alternatives.items()}
    return row, (result, truth, cfg)


def _err(T, truth) -> dict:
    m, deg = pose_error(T, truth)
    return {"mm": round(m * 1000, 3), "deg": round(deg, 4)}


def summarise(rows: list[dict], method: str) -> dict:
    done = [r[method] for r in rows if method in r]
    if not done:
        return {"trials": 0}
    mm = np.array([d["error"]["mm"] for d in done])
    deg = np.array([d["error"]["deg"] for d in done])
    return {"trials": len(done), "accepted": int(sum(d["ok"] for d in done)),
            "trans_err_mm_median": float(np.median(mm)), "rot_err_deg_median": float(np.median(deg)),
            "trans_err_mm_p95": float(np.percentile(mm, 95)),
            "time_s_median": float(np.median([d["time_s"] for d in done])),
            "sim_time_s_median": float(np.median([d["sim_time_s"] for d in done]))}


def gross_outlier(result, truth, cfg) -> dict:
    """Trial 0's in situ data again, view 1's flange pose moved by a gross error."""
    if result.insitu is None or len(result.views) < 3:
        return {"skipped": "no in situ data"}
    views = [CalibrationView(v.points_camera, v.T_base_flange) for v in result.views]
    views[1].T_base_flange = views[1].T_base_flange @ exp_se3(GROSS_OUTLIER)
    start = result.X_table if result.X_table is not None else result.T_flange_camera_before
    r = calibrate_eye_in_hand(views, result.tactile, result.T_world_base, start, cfg.calibration)
    return {"ok": r.ok, "outliers": r.outliers, "flagged": 1 in r.outliers, "error": _err(r.T, truth),
            "problems": r.problems}


def benchmark(args) -> dict:
    base = load_config(args.config or shipped_path("sim"))
    rows, first = [], None
    for t in range(args.trials):
        row, data = run_trial(base, args.seed * 1000 + t, args)
        rows.append(row)
        first = first or data
        print(json.dumps({"trial": t, **{k: row[k]["error"] for k in ("insitu", "grid") if k in row}}), flush=True)
    report = {"protocol": {"trials": args.trials, "seed": args.seed, "object": args.object, "method": args.method,
                           "views": args.views or base.calibration.views,
                           "touches": args.touches if args.touches is not None else base.calibration.touches,
                           "kinematic_noise": "0.3 mm per axis / 0.02 deg", "start_error_max": "2 cm / 5 deg",
                           "depth": "the sim camera's model (config/sim.yaml simulation.depth_noise, camera_effects)"},
              "summary": {m: summarise(rows, m) for m in ("insitu", "grid") if any(m in r for r in rows)},
              "trials": rows}
    if not args.no_extras and args.method in ("insitu", "both"):
        transparent, _ = run_trial(base, args.seed * 1000 + 999, args, material="transparent", views=1, method="insitu")
        report["transparent"] = transparent
        if first is not None:
            report["gross_outlier_view"] = gross_outlier(*first)
    return report


def main(argv=None) -> int:
    args = parse_args(argv)
    report = benchmark(args)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1, default=float))
    print(json.dumps({"summary": report["summary"]}, indent=1))
    return 0
