"""The kinematic-accuracy tool on synthetic trajectories with a known marker offset and noise."""

import numpy as np
import pytest

from calibration.kinematic_accuracy import COLUMNS, kinematic_accuracy, plot, read_csv
from calibration.se3 import exp_se3, pose_error
from core.errors import ConfigError
from core.transforms import matrix_to_quat

OFFSET = exp_se3(np.array([0.02, -0.01, 0.3, 0.01, 0.02, 0.05]))  # T_tool_marker


def write_trajectory(path, rng, noise_m=0.0005, noise_deg=0.05):
    """Four stationary holds joined by moves, 50 Hz; the tracker sees the marker with noise."""
    t = np.arange(0, 12, 0.02)
    holds = [exp_se3(np.array([0.0, 0.0, a, 0.4 + 0.1 * a, 0.1 * a, 0.3])) for a in (0.0, 0.5, 1.0, 1.5)]
    rows = []
    for ti in t:
        seg, phase = int(ti // 3), (ti % 3) / 3
        a = np.clip((phase - 0.5) * 2, 0, 1) if seg < 3 else 0.0  # hold the first half, move the second
        T0, T1 = holds[seg], holds[min(seg + 1, 3)]
        R = T0 @ exp_se3(a * np.array([0, 0, 0.5, *(np.linalg.inv(T0) @ T1)[:3, 3]]))
        M = R @ OFFSET @ exp_se3(np.concatenate([rng.normal(0, np.radians(noise_deg), 3), rng.normal(0, noise_m, 3)]))
        rows.append([ti, *R[:3, 3], *matrix_to_quat(R[:3, :3]), *M[:3, 3], *matrix_to_quat(M[:3, :3])])
    with open(path, "w") as f:
        f.write(",".join(COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.9f}" for v in r) + "\n")


def test_offset_and_error_statistics_are_recovered(tmp_path):
    write_trajectory(tmp_path / "traj.csv", np.random.default_rng(0))
    traj = read_csv(tmp_path / "traj.csv")
    acc = kinematic_accuracy(traj)
    assert acc.stationary.sum() > 200
    off_m, off_deg = pose_error(acc.T_tool_marker, OFFSET)
    assert off_m < 1e-4 and off_deg < 0.01
    # 3-D Gaussian noise of 0.5 mm per axis: the norm's median is 0.5 mm * 1.538 (chi, 3 dof)
    assert acc.position_median_m == pytest.approx(0.0005 * 1.538, rel=0.1)
    assert acc.rotation_median_deg == pytest.approx(0.05 * 1.538, rel=0.1)
    assert 0 < acc.position_mad_m < acc.position_median_m
    plot(traj, acc, tmp_path / "k.png")
    assert (tmp_path / "k.png").stat().st_size > 1000


def test_bad_header_names_the_columns(tmp_path):
    (tmp_path / "bad.csv").write_text("t,x,y\n0,1,2\n")
    with pytest.raises(ConfigError, match="robot_qw"):
        read_csv(tmp_path / "bad.csv")
