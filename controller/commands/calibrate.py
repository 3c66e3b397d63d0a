"""``cell calibrate``: the technician's calibration of the Panda's camera (phase 5 alone), and
``cell calibrate kinematics FILE.csv`` (the kinematic-accuracy tool).

One run: views, touches, the fit, a report (``--report DIR``: JSON, Markdown, PNG) and, when the
result is accepted, the new extrinsic in the calibration file (``calibration.extrinsic_file``, the
previous one kept with a timestamp; a failed or worse one never replaces it). On the real cell the
operator confirms that the object is immobilised before the first touch (``--yes`` for scripts).
``--trials T`` runs the benchmark instead (``bench/calibration.py``), ``--json FILE`` its output.
"""

import json
import sys
from pathlib import Path

from core.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser("calibrate", help="phase 5 alone: calibrate the camera (in situ or grid); "
                                                "'calibrate kinematics FILE.csv': kinematic accuracy")
    p.add_argument("tool", nargs="?", choices=["kinematics"], help="kinematics: the kinematic-accuracy tool")
    p.add_argument("file", nargs="?", help="the CSV of `calibrate kinematics`")
    p.add_argument("--sim", action="store_true", help="the simulated cell (a clamped object and a board)")
    p.add_argument("--config", default=None, help="config file (default: cell.yaml, or sim.yaml with --sim)")
    p.add_argument("--method", default="insitu", choices=("insitu", "grid", "both"))
    p.add_argument("--views", type=int, default=None, help="views (default: calibration.views)")
    p.add_argument("--touches", type=int, default=None, help="touches (default: calibration.touches)")
    p.add_argument("--seed", type=int, default=0, help="scene and start-error seed (sim)")
    p.add_argument("--trials", type=int, default=None, help="run the benchmark over T simulated trials")
    p.add_argument("--object", default="box", help="sim calibration object: box or a category")
    p.add_argument("--json", default=None, help="write the report (or the benchmark) as JSON here")
    p.add_argument("--report", default="runs/calibrate", help="report directory (JSON, Markdown, PNG)")
    p.add_argument("--yes", action="store_true", help="do not ask to confirm that the object is immobilised")
    p.set_defaults(func=cmd_calibrate)


def cmd_calibrate(args) -> int:
    if args.tool == "kinematics":
        return _kinematics(args)
    if args.trials is not None:
        return _benchmark(args)
    return _calibrate(args)


def _kinematics(args) -> int:
    from calibration.kinematic_accuracy import kinematic_accuracy, plot, read_csv

    if not args.file:
        raise ConfigError("cell calibrate kinematics FILE.csv: give the CSV (columns: docs/calibration.md)")
    traj = read_csv(Path(args.file))
    acc = kinematic_accuracy(traj)
    out = Path(args.report)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"samples": len(traj.t_s), "stationary": int(acc.stationary.sum()),
               "position_median_mm": acc.position_median_m * 1000, "position_mad_mm": acc.position_mad_m * 1000,
               "rotation_median_deg": acc.rotation_median_deg, "rotation_mad_deg": acc.rotation_mad_deg,
               "T_tool_marker": acc.T_tool_marker.tolist()}
    (out / "kinematics.json").write_text(json.dumps(summary, indent=1))
    plot(traj, acc, out / "kinematics.png")
    print(f"kinematic accuracy: position {summary['position_median_mm']:.2f} mm median "
          f"(MAD {summary['position_mad_mm']:.2f}), rotation {summary['rotation_median_deg']:.3f} deg median "
          f"(MAD {summary['rotation_mad_deg']:.3f}); {out}/kinematics.json, kinematics.png")
    return 0


def _benchmark(args) -> int:
    import bench.calibration as bench

    if not args.sim:
        raise ConfigError("cell calibrate --trials runs the benchmark on the simulated cell: add --sim")
    argv = ["--json", args.json or str(Path(args.report) / "benchmark.json"), "--trials", str(args.trials),
            "--seed", str(args.seed), "--method", args.method, "--object", args.object]
    argv += ["--views", str(args.views)] if args.views else []
    argv += ["--touches", str(args.touches)] if args.touches is not None else []
    argv += ["--config", args.config] if args.config else []
    return bench.main(argv)


def _calibrate(args) -> int:
    from calibration.report import report_dict, store_extrinsic, write_report
    from config.loader import load_config, shipped_path
    from controller.phases.calibrate.run import run_calibration
    from controller.phases.devices import exploration_devices

    config_path = Path(args.config) if args.config else shipped_path("sim" if args.sim else "cell")
    config = load_config(config_path)
    cell, truth = _cell(args, config)
    confirm = None if args.sim or args.yes else _ask_immobilised
    try:
        cell.start()
        result = run_calibration(exploration_devices(cell), method=args.method, views=args.views,
                                 touches=args.touches, seed=args.seed, colour=getattr(cell, "colour", None),
                                 progress=_progress, before_touching=confirm)
        if truth is not None:
            truth = cell.oracle.T_flange_camera()
    finally:
        cell.close()
    out = Path(args.report)
    target = _extrinsic_file(config, config_path, out)
    written, kept = store_extrinsic(target, result.T, accepted=result.ok, note=f"method {result.method}")
    report = report_dict(result, truth=truth, written=written, kept=kept)
    report["extrinsic_file"] = str(target)
    write_report(out, report, result)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1, default=float))
    _print_outcome(report, target, out)
    return 0 if result.ok else 1


def _cell(args, config):
    if args.sim:
        from controller.phases.calibrate.sim import START_ERROR, CalibrationSimCell, calibration_config, mount_offset
        import numpy as np

        rng = np.random.default_rng([args.seed, 1])
        cfg = calibration_config(config, category=args.object, offset=mount_offset(rng, *START_ERROR))
        cell = CalibrationSimCell(cfg, args.seed, box=args.object == "box")
        return cell, True
    if args.method != "insitu":
        raise ConfigError(f"--method {args.method}: the grid baseline needs the colour stream at its own resolution, "
                          "assembled only in the simulated cell; on the real cell use --method insitu")
    from controller.assembly.real import real_cell

    return real_cell(config), None


def _extrinsic_file(config, config_path: Path, out: Path) -> Path:
    name = config.calibration.extrinsic_file
    if not name:
        return out / "T_flange_camera.yaml"  # no calibration file configured: beside the report
    return Path(name) if Path(name).is_absolute() else config_path.parent / name


def _ask_immobilised() -> None:
    print("Before the UR5 touches it, the calibration object must be immobilised (clamped) on the table.")
    answer = input("Is the object immobilised? [y/N] ").strip().lower()
    if answer not in ("y", "yes"):
        raise ConfigError("calibration stopped before the first touch: immobilise the object, then rerun "
                          "(or pass --yes in scripts)")


def _progress(stage: str, done: int, total: int, note: str) -> None:
    """One line per step (a terminal gets the same lines: the steps take seconds each)."""
    print(f"[{stage} {done}/{total}] {note}", file=sys.stderr if not sys.stdout.isatty() else sys.stdout, flush=True)


def _print_outcome(report: dict, target: Path, out: Path) -> None:
    verdict = "accepted" if report["ok"] else "REJECTED (the current calibration is kept)"
    print(f"calibration {report['method']}: {verdict}; report {out}/calibration.md")
    for p in report["problems"] + [p for k in ("insitu", "grid") if k in report for p in report[k]["problems"]]:
        print(f"  problem: {p}")
    for k in ("insitu", "grid"):
        s = report.get(k)
        if s and "error_vs_truth" in s:
            print(f"  {k}: error against the simulated truth {s['error_vs_truth']['mm']:.2f} mm, "
                  f"{s['error_vs_truth']['deg']:.3f} deg")
    print(f"  extrinsic file {target}: {'written' if report['written'] else 'unchanged'}")
