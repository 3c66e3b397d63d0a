"""The technician's calibration report (JSON, Markdown, PNG) and the calibration file.

The calibration file holds ``T_flange_camera: {xyz, rpy}`` (m, rad); the config names it
(``calibration.extrinsic_file``). A new result replaces it only when it is accepted; the
file it replaces is kept beside it with a timestamp (``NAME.YYYYmmdd-HHMMSS.yaml``).
"""

import json
from datetime import datetime
from pathlib import Path

import numpy as np
import yaml

from calibration.se3 import pose_error
from core.transforms import apply, to_xyz_rpy


def store_extrinsic(path: Path, T_flange_camera: np.ndarray, *, accepted: bool, note: str = "",
                    now: datetime | None = None) -> tuple[bool, Path | None]:
    """Write the new extrinsic when ``accepted``; (written, the kept previous file or None)."""
    if not accepted:
        return False, None
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    kept = None
    if path.exists():
        stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
        kept = path.with_name(f"{path.stem}.{stamp}{path.suffix}")
        path.rename(kept)
    xyz, rpy = to_xyz_rpy(T_flange_camera)
    body = {"T_flange_camera": {"xyz": [float(v) for v in xyz], "rpy": [float(v) for v in rpy]}}
    tmp = path.with_suffix(path.suffix + ".partial")
    tmp.write_text(f"# written by cell calibrate {datetime.now().isoformat(timespec='seconds')} {note}\n"
                   + yaml.safe_dump(body, sort_keys=False))
    tmp.rename(path)
    return True, kept


def report_dict(result, *, truth: np.ndarray | None = None, written: bool = False, kept: Path | None = None) -> dict:
    """Everything a technician needs to judge the calibration (controller.phases.calibrate.CalibrationResult)."""
    out = {"method": result.method, "ok": result.ok, "written": written, "previous_kept_as": str(kept) if kept else None,
           "problems": list(result.problems), "robot_time_s": result.robot_time_s, "wall_s": result.wall_s,
           "inputs": {"views": len(result.views), "view_points": [len(v.points_camera) for v in result.views],
                      "tactile_points": int(len(result.tactile))},
           "T_flange_camera_before": result.T_flange_camera_before.tolist()}
    for name, part in (("insitu", result.insitu), ("grid", result.grid)):
        if part is None:
            continue
        section = {"ok": part.ok, "problems": list(part.problems), "T_flange_camera": part.T.tolist()}
        change = pose_error(part.T, result.T_flange_camera_before)
        section["change_vs_previous"] = {"mm": change[0] * 1000, "deg": change[1]}
        if hasattr(part, "views"):
            section["loo_spread"] = {"mm": part.loo_spread_mm, "deg": part.loo_spread_deg}
            section["outliers"] = part.outliers
            section["per_view"] = [vars(v) for v in part.views]
        if truth is not None:
            e = pose_error(part.T, truth)
            section["error_vs_truth"] = {"mm": e[0] * 1000, "deg": e[1]}
            e0 = pose_error(result.T_flange_camera_before, truth)
            section["start_error_vs_truth"] = {"mm": e0[0] * 1000, "deg": e0[1]}
        out[name] = section
    return out


def markdown(report: dict) -> str:
    lines = [f"# Calibration report ({report['method']})", "",
             f"Result: **{'accepted' if report['ok'] else 'REJECTED: the current calibration is kept'}**; "
             f"file {'written' if report['written'] else 'not written'}"
             + (f", previous kept as `{report['previous_kept_as']}`" if report["previous_kept_as"] else ""), "",
             f"Inputs: {report['inputs']['views']} views, {report['inputs']['tactile_points']} tactile points; "
             f"robot time {report['robot_time_s']:.1f} s, wall {report['wall_s']:.1f} s", ""]
    for p in report["problems"]:
        lines.append(f"- problem: {p}")
    for name in ("insitu", "grid"):
        s = report.get(name)
        if s is None:
            continue
        lines += ["", f"## {name}", "", f"Change against the previous calibration: {s['change_vs_previous']['mm']:.2f} mm, "
                  f"{s['change_vs_previous']['deg']:.3f} deg"]
        if "loo_spread" in s:
            lines.append(f"Uncertainty (leave-one-out spread): {s['loo_spread']['mm']:.2f} mm, {s['loo_spread']['deg']:.3f} deg")
        if "error_vs_truth" in s:
            lines.append(f"Error against the simulated truth: {s['error_vs_truth']['mm']:.2f} mm, "
                         f"{s['error_vs_truth']['deg']:.3f} deg (start: {s['start_error_vs_truth']['mm']:.1f} mm, "
                         f"{s['start_error_vs_truth']['deg']:.2f} deg)")
        lines += [f"- problem: {p}" for p in s["problems"]]
        if "per_view" in s:
            lines += ["", "| view | points | contacts on it | residual RMS (mm) | deviation (mm / deg) | ambiguous | outlier | why |",
                      "|---|---|---|---|---|---|---|---|"]
            for v in s["per_view"]:
                lines.append(f"| {v['index']} | {v['points']} | {v['matched_contacts']} | {v['residual_rms_mm']:.2f} | "
                             f"{v['deviation_mm']:.1f} / {v['deviation_deg']:.2f} | {'yes' if v['ambiguous'] else ''} | "
                             f"{'**yes**' if v['outlier'] else ''} | {'; '.join(v['reasons'])} |")
    return "\n".join(lines) + "\n"


def write_report(out_dir: Path, report: dict, result=None) -> None:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "calibration.json").write_text(json.dumps(report, indent=1, default=float))
    (out_dir / "calibration.md").write_text(markdown(report))
    if result is not None and result.insitu is not None and result.views:
        plot_overlay(result, out_dir / "calibration.png")


def plot_overlay(result, path: Path) -> None:
    """The visual clouds (through the extrinsic before and after) over the tactile cloud, top and side."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    T_wb = result.T_world_base
    for row, (title, X) in enumerate((("before", result.T_flange_camera_before), ("after", result.insitu.T))):
        for col, (a, b) in enumerate(((0, 1), (0, 2))):
            ax = axes[row, col]
            for k, v in enumerate(result.views):
                pts = apply(T_wb @ v.T_base_flange @ X, v.points_camera[::max(1, len(v.points_camera) // 800)])
                ax.scatter(pts[:, a], pts[:, b], s=1, alpha=0.4, label=f"view {k}")
            ax.scatter(result.tactile[:, a], result.tactile[:, b], s=8, c="k", marker="x", label="tactile")
            ax.set(title=f"{title}: {'top' if col == 0 else 'side'}", xlabel="xyz"[a] + " (m)", ylabel="xyz"[b] + " (m)")
            ax.set_aspect("equal")
    axes[0, 0].legend(fontsize=7, markerscale=4)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
