"""The devices the declutter phase drives, and the one place that builds them for the sim.

``DeclutterDevices`` holds the UR5 and the Panda behind ``SafeArm``, the gripper,
the viewer's camera and the fixed mounts (config poses, not world truth).
``sim_devices`` takes a ``SimCell``'s arms from the assembly (``sim_arms``), behind SafeArm.
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from config.schema import CellConfig
from controller.assembly import sim_arms
from controller.safety import SafeArm
from drivers.interfaces import Gripper, RGBDCamera


@dataclass
class DeclutterDevices:
    """Arms (SafeArm), gripper, camera, mount poses (4x4, m) and the sim's target-mask source (or None)."""

    ur5: SafeArm
    panda: SafeArm
    gripper: Gripper
    camera: RGBDCamera
    T_world_ur5_base: np.ndarray
    T_world_panda_base: np.ndarray
    T_tool0_gripper: np.ndarray
    T_flange_camera: np.ndarray
    target_mask_source: Callable[[], np.ndarray] | None = None

    def T_world_camera(self) -> np.ndarray:
        """The camera pose from the Panda's reported flange pose and the configured mount."""
        return self.T_world_panda_base @ self.panda.tool_pose().T_base_tool @ self.T_flange_camera

    def hold(self) -> None:
        """Safe hold after a failure: both arms stop; errors while stopping are not raised over the first."""
        for arm in (self.ur5, self.panda):
            try:
                arm.stop()
            except Exception:  # noqa: BLE001 - a dead link must not hide the failure that led here
                pass


def sim_target_mask(cell) -> Callable[[], np.ndarray]:
    """The simulated camera's ground-truth target mask for the frame just captured (the sim's oracle);
    None when the world has no target."""
    def mask() -> np.ndarray | None:
        truth = cell.camera.last_truth
        if truth is None or "target" not in truth.object_names:
            return None  # no target in this world
        return truth.instance == truth.object_names.index("target") + 1
    return mask


def sim_devices(cell, config: CellConfig) -> DeclutterDevices:
    """A connected ``SimCell``'s devices, the arms behind ``SafeArm``."""
    ur5, panda = sim_arms(cell)
    return DeclutterDevices(ur5, panda, cell.gripper, cell.camera, config.geometry.T_world_ur5_base.matrix(),
                            config.geometry.T_world_panda_base.matrix(), config.ur5.T_tool0_gripper.matrix(),
                            config.panda.T_flange_camera.matrix(), sim_target_mask(cell))
