"""The safety limits of one arm, gathered from the configuration in one place.

``SafeArm`` (controller/safety.py) enforces them before a command leaves the
supervisor. Frames: the workspace is an axis-aligned box in ``world``;
``T_world_base`` places the arm's base; ``tool_points`` are points (m) in the arm's
tool frame (UR5 ``tool0``, Panda ``panda_flange``) that must stay inside the box,
e.g. the flange, the fingertips, the camera.
"""

from dataclasses import dataclass

import numpy as np

from config.schema import Box, CellConfig


@dataclass(frozen=True, eq=False)
class SafetyLimits:
    """Limits of one arm.

    ``q_min``/``q_max`` (rad), ``dq_max`` (rad/s): joint limits. ``max_speed_scale``:
    the largest speed_scale a blocking move may ask for. ``max_tcp_speed_m_s``: the
    fastest any tool point may move while servoing or touching. ``max_contact_force_n``:
    the contact force cap of guarded touches (None: this arm may not touch).
    ``servo_dt_s``: the servo stream's period, which turns setpoint steps into speeds.
    ``path_samples``: joint-space samples checked against the workspace per move.
    """

    arm: str
    workspace: Box
    T_world_base: np.ndarray
    tool_points: tuple[tuple[str, tuple[float, float, float]], ...]
    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    max_tcp_speed_m_s: float
    servo_dt_s: float
    max_contact_force_n: float | None = None
    max_speed_scale: float = 1.0
    path_samples: int = 20

    def __post_init__(self):
        for name in ("T_world_base", "q_min", "q_max", "dq_max"):
            a = np.array(getattr(self, name), dtype=float)
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def tool_points_array(self) -> np.ndarray:
        return np.array([p for _, p in self.tool_points], dtype=float)


def ur5_safety_limits(config: CellConfig) -> SafetyLimits:
    """The toucher: tool0, the gripper origin and its fingertips must stay in the workspace."""
    ur5, gripper = config.ur5, config.gripper
    T_tool0_gripper = ur5.T_tool0_gripper.matrix()
    tip = T_tool0_gripper @ np.array([0.0, 0.0, gripper.finger_root_z_m + gripper.finger.length, 1.0])
    points = (("tool0", (0.0, 0.0, 0.0)), ("gripper", tuple(T_tool0_gripper[:3, 3])), ("fingertips", tuple(tip[:3])))
    lim = ur5.joint_limits
    return SafetyLimits("ur5", ur5.workspace, config.geometry.T_world_ur5_base.matrix(), points, lim.q_min,
                        lim.q_max, lim.dq_max, ur5.max_tcp_speed_m_s, 1.0 / ur5.rtde_frequency_hz,
                        max_contact_force_n=ur5.max_contact_force_n)


def panda_safety_limits(config: CellConfig) -> SafetyLimits:
    """The viewer: the flange and the camera must stay in the workspace; it never touches."""
    panda = config.panda
    points = (("flange", (0.0, 0.0, 0.0)), ("camera", tuple(panda.T_flange_camera.matrix()[:3, 3])))
    lim = panda.joint_limits
    return SafetyLimits("panda", panda.workspace, config.geometry.T_world_panda_base.matrix(), points, lim.q_min,
                        lim.q_max, lim.dq_max, panda.max_tcp_speed_m_s, 1.0 / panda.state_rate_hz,
                        max_contact_force_n=None)
