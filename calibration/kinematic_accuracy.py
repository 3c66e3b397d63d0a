"""The seed's kinematic benchmark: how far the robot's reported tool pose is from where an
external tracker sees a marker on the tool.

CSV in (one header row, one sample per row, SI units, both poses in the robot's base
frame: register the tracker to the base beforehand):
``t_s, robot_x, robot_y, robot_z, robot_qw, robot_qx, robot_qy, robot_qz,
marker_x, marker_y, marker_z, marker_qw, marker_qx, marker_qy, marker_qz``
(m; Hamilton quaternions, scalar first). The marker sits on the tool at an unknown
static offset ``T_tool_marker``; it is estimated from the stationary samples (where the
reported pose moves slower than ``still_m_s`` and ``still_deg_s``), as the SE(3) mean of
``T_base_tool^-1 @ T_base_marker``, so that motion-induced lag does not bias it. The error
of sample k is ``(T_base_tool_k @ T_tool_marker)^-1 @ T_base_marker_k``: its position norm
and rotation angle, summarised by the median and the median absolute deviation.
"""

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calibration.se3 import se3_mean
from core.errors import ConfigError
from core.transforms import invert, make_T, quat_to_matrix, rotation_angle

COLUMNS = ("t_s", "robot_x", "robot_y", "robot_z", "robot_qw", "robot_qx", "robot_qy", "robot_qz",
           "marker_x", "marker_y", "marker_z", "marker_qw", "marker_qx", "marker_qy", "marker_qz")


@dataclass
class Trajectories:
    t_s: np.ndarray
    robot: np.ndarray  # (N,4,4) T_base_tool
    marker: np.ndarray  # (N,4,4) T_base_marker


@dataclass
class KinematicAccuracy:
    T_tool_marker: np.ndarray
    stationary: np.ndarray  # (N,) bool
    position_err_m: np.ndarray  # (N,)
    rotation_err_deg: np.ndarray
    position_median_m: float
    position_mad_m: float
    rotation_median_deg: float
    rotation_mad_deg: float


def read_csv(path: Path) -> Trajectories:
    """Trajectories from the documented CSV; ConfigError naming the column or row at fault."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or tuple(c.strip() for c in rows[0]) != COLUMNS:
        raise ConfigError(f"{path}: the header must be {','.join(COLUMNS)}; got {rows[0] if rows else 'an empty file'}")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], float)
    except ValueError as exc:
        raise ConfigError(f"{path}: a value is not a number ({exc}); every field is a float") from None
    if data.ndim != 2 or data.shape[1] != len(COLUMNS) or len(data) < 3:
        raise ConfigError(f"{path}: need at least 3 rows of {len(COLUMNS)} values, got shape {data.shape}")
    return Trajectories(data[:, 0], _poses(data[:, 1:8]), _poses(data[:, 8:15]))


def _poses(block: np.ndarray) -> np.ndarray:
    return np.stack([make_T(quat_to_matrix(q / np.linalg.norm(q)), p) for p, q in zip(block[:, :3], block[:, 3:])])


def stationary_samples(traj: Trajectories, still_m_s: float, still_deg_s: float) -> np.ndarray:
    """Samples where the reported pose moves slower than both thresholds (to both neighbours)."""
    dt = np.maximum(np.diff(traj.t_s), 1e-9)
    v = np.linalg.norm(np.diff(traj.robot[:, :3, 3], axis=0), axis=1) / dt
    w = np.array([np.degrees(rotation_angle(a[:3, :3].T @ b[:3, :3])) for a, b in zip(traj.robot[:-1], traj.robot[1:])]) / dt
    slow = (v < still_m_s) & (w < still_deg_s)
    still = np.zeros(len(traj.t_s), bool)
    still[1:-1] = slow[:-1] & slow[1:]
    return still


def kinematic_accuracy(traj: Trajectories, *, still_m_s: float = 0.001, still_deg_s: float = 0.1) -> KinematicAccuracy:
    still = stationary_samples(traj, still_m_s, still_deg_s)
    if still.sum() < 3:
        raise ConfigError(f"only {int(still.sum())} stationary samples (slower than {still_m_s} m/s and "
                          f"{still_deg_s} deg/s): record the robot holding still at a few poses")
    offset = se3_mean([invert(R) @ M for R, M, s in zip(traj.robot, traj.marker, still) if s])
    err = [invert(R @ offset) @ M for R, M in zip(traj.robot, traj.marker)]
    pos = np.array([np.linalg.norm(E[:3, 3]) for E in err])
    rot = np.array([np.degrees(rotation_angle(E[:3, :3])) for E in err])
    mad = lambda x: float(np.median(np.abs(x - np.median(x))))  # noqa: E731
    return KinematicAccuracy(offset, still, pos, rot, float(np.median(pos)), mad(pos), float(np.median(rot)), mad(rot))


def plot(traj: Trajectories, acc: KinematicAccuracy, path: Path) -> None:
    """Both trajectories (x, y, z against time) and the position and rotation error over time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_p, ax_e) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    marker_tool = np.array([M @ invert(acc.T_tool_marker) for M in traj.marker])
    for i, name in enumerate("xyz"):
        ax_p.plot(traj.t_s, traj.robot[:, i, 3], label=f"robot {name}")
        ax_p.plot(traj.t_s, marker_tool[:, i, 3], "--", label=f"tracked {name}")
    ax_p.set(ylabel="tool position (m)", title="reported vs tracked tool")
    ax_p.legend(fontsize=7, ncol=3)
    ax_e.plot(traj.t_s, acc.position_err_m * 1000, label="position (mm)")
    ax_r = ax_e.twinx()
    ax_r.plot(traj.t_s, acc.rotation_err_deg, color="tab:red", label="rotation (deg)")
    ax_e.set(xlabel="t (s)", ylabel="position error (mm)")
    ax_r.set_ylabel("rotation error (deg)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
