"""True cell geometry: the nominal config plus seeded, configured perturbations.

The simulated world places its arms, gripper, fingers and camera with these
values; perception, planning and the drivers see only the nominal config. So a
calibration has something real to find, and a wrong mount shows as contact error.
Each pose is perturbed on the right (``T_true = T_nominal @ dT``) by a rotation
vector and a translation drawn per axis from N(0, sigma); the camera mount then by the
configured ``camera_mount_offset`` too (a calibration trial's known start error).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from config.schema import CellConfig, GripperConfig
from core.transforms import make_T


@dataclass(frozen=True)
class TrueGeometry:
    """Where things really are in the simulated cell (4x4 poses, m; see DESIGN.md frames)."""

    T_world_ur5_base: np.ndarray
    T_world_panda_base: np.ndarray
    T_tool0_gripper: np.ndarray
    T_flange_camera: np.ndarray
    gripper: GripperConfig  # the true finger root (finger_root_z_m); the rest as configured

    def offsets_from(self, config: CellConfig) -> dict:
        """Translation (mm) and rotation (deg) of each true pose from its nominal value, for reports."""
        nominal = nominal_poses(config)
        out = {}
        for name, T_nom in nominal.items():
            dT = np.linalg.inv(T_nom) @ getattr(self, name)
            out[name] = {"mm": round(float(np.linalg.norm(dT[:3, 3])) * 1e3, 3),
                         "deg": round(float(np.degrees(Rotation.from_matrix(dT[:3, :3]).magnitude())), 4)}
        out["finger_root_z_m"] = {"mm": round((self.gripper.finger_root_z_m - config.gripper.finger_root_z_m) * 1e3, 3)}
        return out


def nominal_poses(config: CellConfig) -> dict[str, np.ndarray]:
    return {"T_world_ur5_base": config.geometry.T_world_ur5_base.matrix(),
            "T_world_panda_base": config.geometry.T_world_panda_base.matrix(),
            "T_tool0_gripper": config.ur5.T_tool0_gripper.matrix(),
            "T_flange_camera": config.panda.T_flange_camera.matrix()}


def perturbation(rng: np.random.Generator, translation_m: float, rotation_rad: float) -> np.ndarray:
    """A small rigid motion: rotation vector and translation drawn per axis from N(0, sigma)."""
    return make_T(Rotation.from_rotvec(rng.normal(0.0, rotation_rad, 3)).as_matrix(), rng.normal(0.0, translation_m, 3))


def true_geometry(config: CellConfig, seed: int) -> TrueGeometry:
    """The cell's true geometry for one seed (the same seed gives the same cell)."""
    p = config.simulation.perturbation
    rng = np.random.default_rng([seed, p.seed_offset])
    poses = {name: T @ perturbation(rng, p.translation_m, p.rotation_rad) for name, T in nominal_poses(config).items()}
    poses["T_flange_camera"] = poses["T_flange_camera"] @ p.camera_mount_offset.matrix()
    root = config.gripper.finger_root_z_m + rng.normal(0.0, p.translation_m)
    return TrueGeometry(gripper=config.gripper.model_copy(update={"finger_root_z_m": float(root)}), **poses)
