"""The Panda bridge protocol as data: key expressions, payload layouts, codes.

No logic lives here beyond string formatting; ``drivers/panda/messages.py`` encodes
and decodes with these tables and ``docs/panda_bridge.md`` describes them for people.
Every key is ``<prefix>/<suffix>`` with ``prefix`` = ``PandaConfig.key_prefix``
(``cell/panda`` in the shipped configs).
"""

from types import MappingProxyType

from drivers.interfaces import SafetyState

PROTOCOL_VERSION = 1

# suffix -> (zenoh primitive, who declares it, what it carries)
KEYS = MappingProxyType({
    "state": ("publisher + queryable", "bridge", "PandaState, binary STATE_LAYOUT, at the state rate; "
                                                 "a get returns the newest state"),
    "servo": ("publisher", "supervisor", "one joint setpoint, binary SERVO_LAYOUT"),
    "servo/refused": ("publisher", "bridge", "JSON {seq, kind, quantity, value, limit, message}: a servo setpoint "
                                             "the bridge refused (its envelope, or the arm cannot move), and why"),
    "cmd/move_joints": ("queryable", "bridge", "JSON request -> JSON reply when the move ends"),
    "cmd/move_pose": ("queryable", "bridge", "JSON request -> JSON reply when the move ends"),
    "cmd/stop": ("queryable", "bridge", "JSON {} -> JSON reply at standstill"),
    "cmd/recover": ("queryable", "bridge", "JSON {} -> JSON reply after error recovery"),
    "cmd/gripper": ("queryable", "bridge", "JSON request -> JSON reply when the jaws stop"),
    "camera/capture": ("queryable", "bridge (sim --camera)", "JSON {} -> CAPTURE_LAYOUT header + raw images"),
    "sim/fault": ("queryable", "bridge (sim only)", "JSON {fault: ...} -> JSON reply; fault injection"),
    "alive": ("liveliness token", "bridge", "present while the bridge runs"),
    "supervisor/<zid>": ("liveliness token", "supervisor", "present while a client session runs"),
})

COMMANDS = ("move_joints", "move_pose", "stop", "recover", "gripper")


def key(prefix: str, suffix: str) -> str:
    """The full key expression of ``suffix`` (a KEYS entry) under ``prefix``."""
    return f"{prefix.rstrip('/')}/{suffix}"


def command_key(prefix: str, command: str) -> str:
    return key(prefix, f"cmd/{command}")


def supervisor_key(prefix: str, zid: str) -> str:
    return key(prefix, f"supervisor/{zid}")


# --- state: little-endian, fixed size --------------------------------------------------
# (field, struct code, unit and frame). Poses are row-major 4x4 in the Panda base frame
# (panda_link0); libfranka's column-major O_T_EE is converted in the libfranka backend.
STATE_MAGIC = b"PST1"
STATE_LAYOUT = (
    ("magic", "4s", "b'PST1'"),
    ("seq", "Q", "publication counter, +1 per sample"),
    ("t_ns", "q", "bridge time.monotonic_ns() when the state was read"),
    ("q", "7d", "joint positions (rad)"),
    ("dq", "7d", "joint velocities (rad/s)"),
    ("T_base_flange", "16d", "flange pose in panda_link0, row-major (m)"),
    ("wrench_ext", "6d", "estimated external wrench at the stiffness frame K (libfranka O_F_ext_hat_K), base "
                         "frame: fx fy fz (N) mx my mz (Nm); zeros in sim"),
    ("tau_ext", "7d", "estimated external joint torques, filtered (Nm)"),
    ("gripper_width_m", "d", "Franka Hand opening (m); NaN without a hand"),
    ("mode", "B", "ROBOT_MODES code"),
    ("motion", "B", "MOTION_PHASES code (the bridge's own motion state)"),
    ("gripper_grasped", "B", "1 when the hand holds an object"),
    ("reserved", "x", "padding"),
    ("errors", "Q", "bit i set = ERROR_NAMES[i] active (libfranka current_errors)"),
)
STATE_ENCODING = "application/octet-stream;cell.panda.state.v1"

SERVO_LAYOUT = (
    ("seq", "Q", "setpoint counter"),
    ("q", "7d", "joint setpoint (rad)"),
)
SERVO_ENCODING = "application/octet-stream;cell.panda.servo.v1"

# Camera capture reply: a JSON header line (width, height, depth_scale, t_ns,
# T_base_flange row-major) terminated by b"\n", then colour (H*W*3 uint8 RGB), then
# depth (H*W uint16 little-endian, metres = raw / depth_scale).
CAPTURE_ENCODING = "application/octet-stream;cell.panda.rgbd.v1"
COMMAND_ENCODING = "application/json"

# --- robot mode: libfranka RobotMode codes -> the cell's SafetyState ---------------------
ROBOT_MODES = MappingProxyType({
    0: ("other", SafetyState.FAULT),
    1: ("idle", SafetyState.NORMAL),
    2: ("move", SafetyState.NORMAL),
    3: ("guiding", SafetyState.SAFEGUARD_STOP),  # someone hand-guides the arm: no commands
    4: ("reflex", SafetyState.PROTECTIVE_STOP),  # collision / limit reflex: recover first
    5: ("user_stopped", SafetyState.EMERGENCY_STOP),  # user stop button pressed
    6: ("automatic_error_recovery", SafetyState.FAULT),  # transient, during recover
})
MODE_CODES = MappingProxyType({name: code for code, (name, _) in ROBOT_MODES.items()})

# --- the bridge's motion phase -----------------------------------------------------------
MOTION_PHASES = ("idle", "moving", "servo", "stopping", "halted")
MOTION_CODES = MappingProxyType({name: i for i, name in enumerate(MOTION_PHASES)})

# --- libfranka Errors fields, in bit order (pylibfranka 0.21 Errors properties) ---------
ERROR_NAMES = (
    "joint_position_limits_violation",
    "cartesian_position_limits_violation",
    "self_collision_avoidance_violation",
    "joint_velocity_violation",
    "cartesian_velocity_violation",
    "force_control_safety_violation",
    "joint_reflex",
    "cartesian_reflex",
    "max_goal_pose_deviation_violation",
    "max_path_pose_deviation_violation",
    "cartesian_velocity_profile_safety_violation",
    "joint_position_motion_generator_start_pose_invalid",
    "joint_motion_generator_position_limits_violation",
    "joint_motion_generator_velocity_limits_violation",
    "joint_motion_generator_velocity_discontinuity",
    "joint_motion_generator_acceleration_discontinuity",
    "cartesian_position_motion_generator_start_pose_invalid",
    "cartesian_motion_generator_elbow_limit_violation",
    "cartesian_motion_generator_velocity_limits_violation",
    "cartesian_motion_generator_velocity_discontinuity",
    "cartesian_motion_generator_acceleration_discontinuity",
    "cartesian_motion_generator_elbow_sign_inconsistent",
    "cartesian_motion_generator_start_elbow_invalid",
    "cartesian_motion_generator_joint_position_limits_violation",
    "cartesian_motion_generator_joint_velocity_limits_violation",
    "cartesian_motion_generator_joint_velocity_discontinuity",
    "cartesian_motion_generator_joint_acceleration_discontinuity",
    "cartesian_position_motion_generator_invalid_frame",
    "force_controller_desired_force_tolerance_violation",
    "controller_torque_discontinuity",
    "start_elbow_sign_inconsistent",
    "communication_constraints_violation",
    "power_limit_violation",
    "joint_p2p_insufficient_torque_for_planning",
    "tau_j_range_violation",
    "instability_detected",
    "joint_move_in_wrong_direction",
    "cartesian_spline_motion_generator_violation",
    "joint_via_motion_generator_planning_joint_limit_violation",
    "base_acceleration_initialization_timeout",
    "base_acceleration_invalid_reading",
)

# --- commands: request fields (name -> (type, default or REQUIRED, meaning)) -----------
REQUIRED = object()
COMMAND_FIELDS = MappingProxyType({
    "move_joints": {
        "q": ("list[7] float", REQUIRED, "target joint positions (rad)"),
        "speed_scale": ("float", 0.5, "fraction (0, 1] of the velocity/acceleration limits"),
        "timeout_s": ("float", 30.0, "refuse a longer move; abort one that runs over"),
    },
    "move_pose": {
        "T_base_flange": ("list[16] float", REQUIRED, "target flange pose, row-major, panda_link0 (m)"),
        "linear": ("bool", False, "straight line of the flange origin, fixed orientation"),
        "speed_scale": ("float", 0.5, "fraction (0, 1]; linear: of max_tcp_speed_m_s"),
        "timeout_s": ("float", 30.0, "as move_joints"),
    },
    "stop": {},
    "recover": {},
    "gripper": {
        "action": ("str", REQUIRED, "one of GRIPPER_ACTIONS"),
        "width_m": ("float", 0.08, "target opening (m) for move / grasp"),
        "speed_m_s": ("float", 0.05, "jaw speed (m/s)"),
        "force_n": ("float", 20.0, "grasp force (N)"),
        "epsilon_m": ("float", 0.005, "grasp tolerance inner and outer (m)"),
        "timeout_s": ("float", 10.0, "abort a jaw motion that runs over"),
    },
})
GRIPPER_ACTIONS = ("home", "move", "grasp", "stop")

# Error replies: query.reply_err with JSON {"kind": KIND, "message": text}. The client
# raises the exception class named here (core.errors).
ERROR_KINDS = MappingProxyType({
    "safety": "SafetyStop",  # refused: limits, workspace, robot not in a state to move
    "timeout": "DeviceTimeout",  # longer than timeout_s, or ran over it (arm then stopped)
    "busy": "DeviceError",  # another motion is running; stop it first
    "stopped": "DeviceError",  # interrupted by a stop command or a vanished supervisor
    "fault": "DeviceError",  # the robot faulted (reflex, communication); recover first
    "bad_request": "DeviceError",  # malformed payload
    "unsupported": "DeviceError",  # e.g. camera capture without --camera
})
