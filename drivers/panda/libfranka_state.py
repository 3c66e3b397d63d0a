"""pylibfranka ``RobotState`` -> the bridge's ``PandaState``: the one place where
libfranka's conventions are converted.

- ``O_T_EE`` and ``F_T_EE`` are 16 floats, column-major; the bridge publishes the
  flange pose ``T_base_flange = O_T_EE @ inv(F_T_EE)``, row-major, because the
  cell's frames (camera extrinsic, kinematics) hang off the flange, not off
  whatever end effector is configured in Desk.
- ``O_F_ext_hat_K``: estimated external wrench in the base frame (N, Nm).
- ``robot_mode``: pybind enum, its integer value is the libfranka RobotMode code.
- ``current_errors``: an Errors object with one boolean property per ERROR_NAMES entry.

RobotState cannot be constructed from Python, so this works on any object with those
attributes (tests use a namespace).
"""

import numpy as np

from core.transforms import invert
from drivers.panda.keys import ERROR_NAMES
from drivers.panda.messages import PandaState


def column_major_4x4(values) -> np.ndarray:
    """A 4x4 from libfranka's 16 column-major floats."""
    a = np.asarray(values, dtype=float)
    if a.size != 16:
        raise ValueError(f"expected 16 floats for a column-major pose, got {a.size}")
    return a.reshape(4, 4, order="F")


def error_mask_of(errors) -> int:
    """Bit mask over ERROR_NAMES of a pylibfranka Errors object (unknown fields read False)."""
    mask = 0
    for i, name in enumerate(ERROR_NAMES):
        if getattr(errors, name, False):
            mask |= 1 << i
    return mask


def state_from_robot_state(rs, *, t_ns: int, motion_code: int, gripper_width_m: float = float("nan"),
                           gripper_grasped: bool = False) -> PandaState:
    T_base_flange = column_major_4x4(rs.O_T_EE) @ invert(column_major_4x4(rs.F_T_EE))
    return PandaState(seq=0, t_ns=t_ns, q=np.array(rs.q, float), dq=np.array(rs.dq, float),
                      T_base_flange=T_base_flange, wrench_ext=np.array(rs.O_F_ext_hat_K, float),
                      tau_ext=np.array(rs.tau_ext_hat_filtered, float), gripper_width_m=gripper_width_m,
                      gripper_grasped=gripper_grasped, mode=int(rs.robot_mode), motion=motion_code,
                      errors=error_mask_of(rs.current_errors))
