"""The safety limits of one arm, gathered from the configuration in one place.

Two envelopes enforce them: ``SafeArm`` in the supervisor (controller/safety.py) and
the Panda bridge in its own process (drivers/panda/bridge_limits.py), both through
``planning/envelope.py``. They live here, below both, so the two read the same numbers.

Frames: the workspace is an axis-aligned box in ``world``; ``T_world_base`` places the
arm's base; ``tool_points`` are points (m) and ``tool_boxes`` body boxes in the arm's
tool frame (UR5 ``tool0``, Panda ``panda_flange``); ``obstacles`` are world-frame boxes
(the floor slab under the table top, and ``geometry.obstacles``).
"""

from dataclasses import dataclass

import numpy as np

from config.schema import Box, CellConfig
from core.transforms import make_T

# The floor slab, its top at the table top (world z = 0), is this thick and reaches this far beyond
# the table and the workspace (m): a link anywhere within an arm's reach is checked, also beyond
# the table's edge.
FLOOR_THICKNESS_M, FLOOR_MARGIN_M = 0.05, 2.0


@dataclass(frozen=True, eq=False)
class BoxSpec:
    """A box as plain data: ``half_extents`` (m) along its own axes, ``T_frame_box`` its centre's pose."""

    name: str
    half_extents: tuple[float, float, float]
    T_frame_box: np.ndarray


@dataclass(frozen=True, eq=False)
class SafetyLimits:
    """Limits of one arm.

    ``q_min``/``q_max`` (rad), ``dq_max`` (rad/s), ``ddq_max`` (rad/s^2), ``dddq_max``
    (rad/s^3): joint limits. ``max_speed_scale``: the largest speed_scale a blocking move
    may ask for. ``max_tcp_speed_m_s``: the fastest any tool point may move while
    servoing or touching. ``max_contact_force_n``: the contact force cap of guarded
    touches (None: this arm may not touch); ``max_guarded_travel_m``: the longest guarded
    move. ``servo_dt_s``: the servo stream's period, which turns setpoint steps into
    speeds. ``path_samples``: the fewest samples checked along any path.
    """

    arm: str
    robot: str  # "ur5" or "panda": which kinematic model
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
    ddq_max: np.ndarray | None = None
    dddq_max: np.ndarray | None = None
    tool_boxes: tuple[BoxSpec, ...] = ()
    obstacles: tuple[BoxSpec, ...] = ()
    max_guarded_travel_m: float | None = None
    force_guard_n: float | None = None  # guarded moves stop on this rise of the arm's force reading (N)
    ur_model: str = "ur5"  # the UR arm's model (config/ur_models.py) when robot is "ur5"

    def __post_init__(self):
        for name in ("T_world_base", "q_min", "q_max", "dq_max", "ddq_max", "dddq_max"):
            if getattr(self, name) is None:
                continue
            a = np.array(getattr(self, name), dtype=float)
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def tool_points_array(self) -> np.ndarray:
        return np.array([p for _, p in self.tool_points], dtype=float)


def floor_and_obstacles(config: CellConfig, workspace: Box) -> tuple[BoxSpec, ...]:
    """The floor slab (top at the table top) and the configured static obstacles, world frame."""
    top = 0.0
    table = config.geometry.table
    half_x = max(table.size_xy[0] / 2, *np.abs([workspace.min[0], workspace.max[0]])) + FLOOR_MARGIN_M
    half_y = max(table.size_xy[1] / 2, *np.abs([workspace.min[1], workspace.max[1]])) + FLOOR_MARGIN_M
    floor = BoxSpec("table", (half_x, half_y, FLOOR_THICKNESS_M / 2),
                    make_T(None, [0.0, 0.0, top - FLOOR_THICKNESS_M / 2]))
    boxes = [floor]
    for o in config.geometry.obstacles:
        lo, hi = np.asarray(o.min), np.asarray(o.max)
        boxes.append(BoxSpec(f"obstacle {o.name}", tuple((hi - lo) / 2), make_T(None, (hi + lo) / 2)))
    return tuple(boxes)


def _press_allowance_m(workspace: Box) -> float:
    """How far (m) the toucher's fingertips may press below the table top: the workspace floor's depth."""
    return max(0.0, -workspace.min[2])


def _ur5_tool_boxes(config: CellConfig) -> tuple[BoxSpec, ...]:
    """The gripper body and the space both fingers sweep over the whole stroke, in tool0. The finger
    box stops the press allowance short of the tips: the last millimetres are the tip points' (a touch
    may press that far into the table top, and no further)."""
    g = config.gripper
    T = config.ur5.T_tool0_gripper.matrix()
    bx, by = g.body_size_xy_m
    body = BoxSpec("gripper body", (bx / 2, by / 2, g.finger_root_z_m / 2),
                   T @ make_T(None, [0.0, 0.0, g.finger_root_z_m / 2]))
    span_y = g.stroke_m / 2 + g.finger.thickness
    length = g.finger.length - _press_allowance_m(config.ur5.workspace)
    fingers = BoxSpec("fingers", (g.finger.width / 2, span_y, length / 2),
                      T @ make_T(None, [0.0, 0.0, g.finger_root_z_m + length / 2]))
    return body, fingers


def _ur5_tool_points(config: CellConfig) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    """tool0, the gripper origin, the fingertips' centre and the four corners the tips reach over the stroke."""
    g = config.gripper
    T = config.ur5.T_tool0_gripper.matrix()
    z_tip = g.finger_root_z_m + g.finger.length
    x, y = g.finger.width / 2, g.stroke_m / 2 + g.finger.thickness
    local = [("tool0", None), ("gripper", (0.0, 0.0, 0.0)), ("fingertips", (0.0, 0.0, z_tip))]
    local += [(f"fingertip corner {i}", (sx * x, sy * y, z_tip))
              for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)))]
    return tuple((name, (0.0, 0.0, 0.0) if p is None else tuple((T @ np.array([*p, 1.0]))[:3])) for name, p in local)


def ur5_safety_limits(config: CellConfig) -> SafetyLimits:
    """The toucher: tool0, the gripper origin and its fingertips must stay in the workspace."""
    ur5 = config.ur5
    points = _ur5_tool_points(config)
    lim = ur5.joint_limits
    return SafetyLimits("ur5", "ur5", ur5.workspace, config.geometry.T_world_ur5_base.matrix(), points, lim.q_min,
                        lim.q_max, lim.dq_max, ur5.max_tcp_speed_m_s, 1.0 / ur5.rtde_frequency_hz,
                        max_contact_force_n=ur5.max_contact_force_n, ddq_max=lim.ddq_max, dddq_max=lim.dddq_max,
                        tool_boxes=_ur5_tool_boxes(config), obstacles=floor_and_obstacles(config, ur5.workspace),
                        max_guarded_travel_m=ur5.max_guarded_travel_m, force_guard_n=ur5.force_guard_n,
                        ur_model=ur5.model)


def panda_safety_limits(config: CellConfig) -> SafetyLimits:
    """The viewer: the flange and the camera must stay in the workspace; it never touches."""
    panda = config.panda
    T_flange_camera = panda.T_flange_camera.matrix()
    points = (("flange", (0.0, 0.0, 0.0)), ("camera", tuple(T_flange_camera[:3, 3])))
    size = np.asarray(panda.camera_body_size_m)
    camera = BoxSpec("camera body", tuple(size / 2), T_flange_camera @ make_T(None, [0.0, 0.0, -size[2] / 2]))
    lim = panda.joint_limits
    return SafetyLimits("panda", "panda", panda.workspace, config.geometry.T_world_panda_base.matrix(), points,
                        lim.q_min, lim.q_max, lim.dq_max, panda.max_tcp_speed_m_s, 1.0 / panda.state_rate_hz,
                        max_contact_force_n=None, ddq_max=lim.ddq_max, dddq_max=lim.dddq_max,
                        tool_boxes=(camera,), obstacles=floor_and_obstacles(config, panda.workspace))
