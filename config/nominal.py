"""The cell's geometry as the configuration states it: what the planners and the estimators use.

The simulated world draws its true geometry from these values plus perturbations
(``sim_fakes/world/truth.py``); the difference is what calibration corrects.
"""

from dataclasses import dataclass

import numpy as np

from config.schema import CellConfig


@dataclass(frozen=True)
class NominalGeometry:
    """The cell geometry the config states (what calibration would correct), 4x4 poses."""

    T_world_ur5_base: np.ndarray
    T_world_panda_base: np.ndarray
    T_tool0_gripper: np.ndarray
    T_flange_camera: np.ndarray

    @classmethod
    def of(cls, config: CellConfig) -> "NominalGeometry":
        return cls(config.geometry.T_world_ur5_base.matrix(), config.geometry.T_world_panda_base.matrix(),
                   config.ur5.T_tool0_gripper.matrix(), config.panda.T_flange_camera.matrix())
