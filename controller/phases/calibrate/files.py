"""The calibration's files, each written atomically (a temporary sibling renamed into place):
``calibration.json``, ``calibration.md``, ``calibration.png`` (``calibration.report``) and, for an
accepted result, the candidate extrinsic ``T_flange_camera.yaml``."""

import os
from pathlib import Path

import yaml

from calibration.report import markdown, plot_overlay
from controller.supervisor.run_record import atomic_write, to_json
from core.transforms import to_xyz_rpy


def write_calibration(out_dir: Path, report: dict, result) -> list[Path]:
    """The report (and the accepted extrinsic) in ``out_dir``; the paths written."""
    out_dir = Path(out_dir)
    paths = [out_dir / "calibration.json", out_dir / "calibration.md"]
    atomic_write(paths[0], to_json(report).encode())
    atomic_write(paths[1], markdown(report).encode())
    if result.insitu is not None and result.views:
        tmp = out_dir / ".calibration.png.tmp.png"
        plot_overlay(result, tmp)
        os.replace(tmp, out_dir / "calibration.png")
        paths.append(out_dir / "calibration.png")
    if result.ok:
        xyz, rpy = to_xyz_rpy(result.T)
        body = {"T_flange_camera": {"xyz": [float(v) for v in xyz], "rpy": [float(v) for v in rpy]}}
        paths.append(out_dir / "T_flange_camera.yaml")
        atomic_write(paths[-1], yaml.safe_dump(body, sort_keys=False).encode())
    return paths
