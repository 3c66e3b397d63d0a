"""The cell's configuration schema (pydantic v2; unknown keys are errors).

Units are SI throughout: metres, radians, seconds, newtons, hertz. Poses are
given as ``{xyz: [m, m, m], rpy: [rad, rad, rad]}`` and turned into ``T_a_b``
matrices by :meth:`Pose.matrix`.
"""

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from config.base import Section
from config.calibration import CalibrationConfig, KinematicNoise
from config.operating import OperatingConfig
from config.simulation_models import CameraEffects, ContactModel, DepthNoise, TaxelModel
from config.supervisor import SupervisorConfig
from config.ur_models import ur_model
from core.transforms import from_xyz_rpy

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
PositiveFloat = Annotated[float, Field(gt=0)]


class Pose(Section):
    """A rigid pose: position (m) and roll-pitch-yaw about fixed x, y, z (rad)."""

    xyz: Vec3 = [0.0, 0.0, 0.0]
    rpy: Vec3 = [0.0, 0.0, 0.0]

    def matrix(self) -> np.ndarray:
        return from_xyz_rpy(self.xyz, self.rpy)


class Box(Section):
    """An axis-aligned box in the world frame (m), e.g. a robot's allowed workspace."""

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self):
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if lo >= hi:
                raise ValueError(f"min.{axis}={lo} must be below max.{axis}={hi}")
        return self

    def contains(self, p) -> bool:
        p = np.asarray(p, float)
        return bool(np.all(p >= self.min) and np.all(p <= self.max))


class Table(Section):
    """The table top; the world frame sits at its centre, z up, on its surface."""

    size_xy: Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)] = [1.2, 0.8]
    thickness: PositiveFloat = 0.04


class Obstacle(Box):
    """A static obstacle (fixture, sensor stand, wall) as a world-frame box (m) that no arm link may touch."""

    name: str


class CellGeometry(Section):
    """Where the robots stand in the world (table) frame, and the static obstacles around them."""

    table: Table = Table()
    T_world_ur5_base: Pose
    T_world_panda_base: Pose
    obstacles: list[Obstacle] = []


class JointLimits(Section):
    """Per-joint limits: position (rad), velocity (rad/s), acceleration (rad/s^2), jerk (rad/s^3)."""

    q_min: list[float]
    q_max: list[float]
    dq_max: list[PositiveFloat]
    ddq_max: list[PositiveFloat]
    dddq_max: list[PositiveFloat]

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.q_min)
        for name in ("q_max", "dq_max", "ddq_max", "dddq_max"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} entries, q_min has {n}")
        for i, (lo, hi) in enumerate(zip(self.q_min, self.q_max)):
            if lo >= hi:
                raise ValueError(f"joint {i}: q_min={lo} must be below q_max={hi}")
        return self


class UR5Config(Section):
    """The toucher: a UR arm reached through RTDE.

    ``model`` picks the DH parameters, the RTDE rate limit and the controller version
    (config/ur_models.py): a CB3 UR5 streams at most 125 Hz, a UR5e 500 Hz.
    """

    host: str = "192.168.1.10"
    model: Literal["ur5", "ur5e", "ur10", "ur10e"] = "ur5"
    rtde_frequency_hz: PositiveFloat = 125.0
    connect_timeout_s: PositiveFloat = 5.0
    joint_limits: JointLimits
    workspace: Box
    max_tcp_speed_m_s: PositiveFloat = 0.25
    max_contact_force_n: PositiveFloat = 15.0
    # A guarded move stops when the controller's TCP force estimate rises this much (N) over its
    # reading at the move's start (the mean of its first readings): a bare finger or the
    # arm's body pressing something, which no taxel feels, ends the move before the controller's
    # protective stop (CB3: 50 N at the lowest) holds the cell. Over the estimate's noise.
    force_guard_n: PositiveFloat = 15.0
    T_tool0_gripper: Pose = Pose(xyz=[0.0, 0.0, 0.0])
    # Added with the RTDE driver (drivers/ur5/rtde.py, docs/ur5.md); defaults fit the seed cell.
    # servoJ lookahead (s, UR range 0.03-0.2: the arm lags the stream by about this) and gain (100-2000).
    servo_lookahead_s: Annotated[float, Field(ge=0.03, le=0.2)] = 0.05
    servo_gain: Annotated[float, Field(ge=100, le=2000)] = 500.0
    # RTDE watchdog while streaming: the controller stops the program when inputs arrive slower.
    watchdog_min_frequency_hz: PositiveFloat = 10.0
    # The controller timestamp must advance within this (s), else the link counts as lost.
    liveness_timeout_s: PositiveFloat = 0.05
    # reconnect(): attempts and the pause between them (s); how long to wait (s) for ur_rtde's own
    # threads to give up a stalled link (its reads time out after 2.5 s) before building new interfaces.
    reconnect_retries: Annotated[int, Field(ge=1)] = 3
    reconnect_backoff_s: PositiveFloat = 0.25
    link_release_timeout_s: PositiveFloat = 6.0
    # Recovery from a protective stop without an explicit operator acknowledgement (recover()).
    allow_auto_recovery: bool = False
    recovery_timeout_s: PositiveFloat = 10.0
    # Joint deceleration of stops (rad/s^2) and the ramp of guarded moves along their line (m/s^2).
    stop_deceleration_rad_s2: PositiveFloat = 4.0
    guarded_acceleration_m_s2: PositiveFloat = 0.5
    # ur_rtde's check that the pendant is in Remote Control: on for every real robot; the cell's
    # assembly turns it off only for fake controllers (which have no pendant).
    remote_control_check: bool = True
    # The longest guarded move (m) the safety envelope accepts (controller/safety.py, docs/safety.md).
    max_guarded_travel_m: PositiveFloat = 0.15

    @model_validator(mode="after")
    def _rate_fits_model(self):
        arm = ur_model(self.model)
        if self.rtde_frequency_hz > arm.max_rtde_hz:
            raise ValueError(
                f"rtde_frequency_hz={self.rtde_frequency_hz:g} is above what a {self.model} ({arm.series}) "
                f"streams ({arm.max_rtde_hz:g} Hz); set rtde_frequency_hz <= {arm.max_rtde_hz:g} or the "
                f"model the cell really has")
        return self


class PandaConfig(Section):
    """The viewer: a Franka Panda behind a Zenoh bridge."""

    robot_ip: str = "172.16.0.2"
    bridge_endpoint: str = "tcp/127.0.0.1:7447"
    key_prefix: str = "cell/panda"
    state_rate_hz: Annotated[float, Field(ge=100)] = 200.0
    command_timeout_s: PositiveFloat = 10.0
    joint_limits: JointLimits
    workspace: Box
    T_flange_camera: Pose
    # Added with the Zenoh bridge (docs/panda_bridge.md). connect_timeout_s: how long
    # connect() waits for the bridge's liveliness token and first state (s);
    # state_timeout_s: a state older than this means the bridge is unresponsive (s);
    # link_lease_s: Zenoh link lease, bounds detection of a silently dead link (s);
    # servo_timeout_s: the bridge brakes when servo setpoints pause longer (s);
    # max_tcp_speed_m_s: flange speed cap for servo streams and linear moves (m/s).
    connect_timeout_s: PositiveFloat = 5.0
    state_timeout_s: PositiveFloat = 0.25
    link_lease_s: Annotated[float, Field(ge=0.1)] = 1.0
    servo_timeout_s: PositiveFloat = 0.1
    max_tcp_speed_m_s: PositiveFloat = 0.5
    # TLS for tls/host:port endpoints: PEM paths, empty = unused; certificate and key
    # on both sides enable mutual TLS.
    tls_root_ca: str = ""
    tls_certificate: str = ""
    tls_private_key: str = ""
    # The bridge's access control (docs/safety.md): only a session whose TLS client certificate
    # has this common name may command the bridge; required whenever it listens beyond loopback.
    supervisor_cert_cn: str = "supervisor"
    # The camera body as a box (m) along the camera frame's x, y, z, behind its optical origin (-z),
    # checked against the table and obstacles by the safety envelope (Azure Kinect: 103x39x126 mm).
    camera_body_size_m: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] = [0.103, 0.039, 0.126]


class FingerGeometry(Section):
    """One finger's body as a box in its own frame (m).

    Finger frame: origin at the centre of the inner (gripping) face, +z along the
    finger towards the tip, +y out of the inner face towards the other finger,
    +x completing a right-handed frame.
    """

    length: PositiveFloat = 0.075
    width: PositiveFloat = 0.032
    thickness: PositiveFloat = 0.014


class GripperConfig(Section):
    """Robotiq 2F-140 over Modbus RTU; fingers modelled as parallel jaws."""

    port: str = "/dev/ttyUSB0"
    serial_number: str = ""
    baudrate: int = 115200
    slave_id: Annotated[int, Field(ge=1, le=247)] = 9
    stroke_m: PositiveFloat = 0.140
    max_speed_m_s: PositiveFloat = 0.25
    max_force_n: PositiveFloat = 125.0
    activation_timeout_s: PositiveFloat = 5.0
    finger: FingerGeometry = FingerGeometry()
    finger_root_z_m: PositiveFloat = 0.17
    # The gripper body from its origin up to the finger roots, as a box (m, gripper x and y),
    # checked against the table and obstacles by the safety envelope (2F-140: about 69 x 149 mm).
    body_size_xy_m: Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)] = [0.069, 0.149]
    # Added for the Modbus driver: how long one request may wait for its reply (s),
    # and the status poll period while waiting for a move or activation (s).
    modbus_timeout_s: PositiveFloat = 0.1
    poll_period_s: PositiveFloat = 0.01


class PadLayout(Section):
    """A rectangular taxel grid on one face of a finger.

    ``face`` is where the pad sits: ``inner`` (gripping face, normal +y),
    ``outer`` (back face, normal -y) or ``tip`` (end face, normal +z).
    ``rows`` run along the finger's length (z; along x on the tip), ``cols``
    across its width (x; across the thickness on the tip).
    """

    name: str
    face: Literal["inner", "outer", "tip"]
    rows: Annotated[int, Field(ge=1)]
    cols: Annotated[int, Field(ge=1)]
    pitch_m: PositiveFloat
    centre_offset_m: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]


class TactileSensorConfig(Section):
    """One tactile array on one finger; contact at normalised force >= tau_f."""

    name: str
    kind: Literal["xela", "contactile"]
    transport: Literal["can", "websocket", "serial", "sim"]
    port: str = ""
    serial_number: str = ""
    finger: Literal["left", "right"]
    pads: Annotated[list[PadLayout], Field(min_length=1)]
    tau_f: Annotated[float, Field(gt=1.0)] = 1.1
    force_ref_n: PositiveFloat = 1.0
    baseline_samples: Annotated[int, Field(ge=1)] = 100
    rate_hz: PositiveFloat = 100.0
    # A guarded touch stops when the newest frame is older than this many periods.
    stale_periods: Annotated[int, Field(ge=1, le=1000)] = 3
    # Transport details (added with the tactile drivers; defaults fit the seed cell).
    # XELA raw CAN: python-can interface and channel ("" = use ``port``), CAN bit rate,
    # the board id of the start frame (std id 0x200|board) and the serial baud rate of
    # an slcan adapter (FTDI, 3 Mbaud).
    can_interface: Literal["slcan", "socketcan", "pcan", "virtual"] = "slcan"
    can_channel: str = ""
    can_bitrate: Annotated[int, Field(gt=0)] = 1_000_000
    serial_baudrate: Annotated[int, Field(gt=0)] = 3_000_000
    xela_board_id: Annotated[int, Field(ge=0, le=0xFF)] = 1
    # Raw XELA counts per newton along the taxel's (shear x, shear y, normal z) axes;
    # per-model calibration values, used when no calibrated stream is available.
    counts_per_n: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] = [350.0, 350.0, 1000.0]
    # XELA vendor server (xela_server): WebSocket URL and the sensor's key in its messages.
    websocket_url: str = "ws://127.0.0.1:5000"
    server_sensor_key: str = "1"

    @model_validator(mode="after")
    def _transport_fits_kind(self):
        allowed = {"xela": {"can", "websocket", "sim"}, "contactile": {"serial", "sim"}}
        if self.transport not in allowed[self.kind]:
            raise ValueError(
                f"transport {self.transport!r} is not available for {self.kind}; "
                f"use one of {sorted(allowed[self.kind])}"
            )
        return self


class Intrinsics(Section):
    """Pinhole intrinsics of the depth-aligned colour image (pixels)."""

    width: Annotated[int, Field(gt=0)]
    height: Annotated[int, Field(gt=0)]
    fx: PositiveFloat
    fy: PositiveFloat
    cx: float
    cy: float
    distortion: list[float] = []

    @model_validator(mode="after")
    def _centre_inside(self):
        if not (0 <= self.cx < self.width and 0 <= self.cy < self.height):
            raise ValueError(f"principal point ({self.cx}, {self.cy}) lies outside the {self.width}x{self.height} image")
        return self

    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


class CameraConfig(Section):
    """The viewer's RGB-D camera; raw depth / depth_scale = metres."""

    kind: Literal["azure_kinect", "realsense", "sim", "replay"]
    serial_number: str = ""
    intrinsics: Intrinsics
    depth_scale: PositiveFloat = 1000.0
    depth_min_m: PositiveFloat = 0.5
    depth_max_m: PositiveFloat = 3.86
    fps: PositiveFloat = 30.0
    frame_timeout_s: PositiveFloat = 1.0
    # Added with the real camera drivers (docs/cameras.md); the simulated camera ignores them.
    # device_index picks among several cameras of one kind; depth_mode is the Azure Kinect's;
    # colour_resolution names the colour stream (480p is RealSense only, 1440p+ Azure only).
    # align_depth_to_colour: true warps depth into the colour camera, false registers colour
    # to the depth camera; None takes the kind's default (Azure Kinect false, RealSense true).
    # use_factory_intrinsics: take intrinsics from the device; its size must match `intrinsics`.
    device_index: Annotated[int, Field(ge=0)] = 0
    depth_mode: Literal["nfov_2x2binned", "nfov_unbinned", "wfov_2x2binned", "wfov_unbinned"] = "nfov_unbinned"
    colour_resolution: Literal["480p", "720p", "1080p", "1440p", "1536p", "2160p", "3072p"] = "720p"
    align_depth_to_colour: bool | None = None
    use_factory_intrinsics: bool = True
    # The camera process (real cameras): its start-up deadline (s) and how often it may be restarted.
    startup_timeout_s: PositiveFloat = 30.0
    max_restarts: Annotated[int, Field(ge=0)] = 3
    # kind replay: a recording directory, an Azure Kinect .mkv or a RealSense .bag.
    replay_path: str = ""
    replay_loop: bool = False

    @model_validator(mode="after")
    def _range(self):
        if self.depth_min_m >= self.depth_max_m:
            raise ValueError(f"depth_min_m={self.depth_min_m} must be below depth_max_m={self.depth_max_m}")
        if self.kind == "replay" and not self.replay_path:
            raise ValueError("kind 'replay' needs replay_path: a recording directory, .mkv or .bag file")
        return self


class Perturbation(Section):
    """True geometry = nominal config + seeded perturbation (1-sigma per axis) in the simulated cell."""

    translation_m: Annotated[float, Field(ge=0)] = 0.0005
    rotation_rad: Annotated[float, Field(ge=0)] = 0.0017  # 0.1 deg
    seed_offset: int = 7919  # the draw is seeded by simulation.seed + this
    # A known extra offset of the true camera mount (on the right of the perturbed one), for
    # calibration trials that start from a mount wrong by centimetres (bench/calibration.py).
    camera_mount_offset: Pose = Pose()


class SimulationConfig(Section):
    """The simulated world: scene generation, sensor noise and time step."""

    seed: int = 0
    target_category: Literal["any", "bottle", "cup", "mug", "wine_glass", "spray_bottle", "detergent_bottle"] = "any"
    # The target's material; "any" draws it with material_weights like every other object's. A set
    # material replaces the drawn one after the draw, so the rest of the scene stays the seed's.
    target_material: Literal["any", "opaque", "transparent", "specular"] = "any"
    clutter_count: Annotated[int, Field(ge=0, le=40)] = 8
    resting_on_target: Annotated[int, Field(ge=0, le=2)] = 1
    leaning_on_target: Annotated[int, Field(ge=0, le=3)] = 1
    placement_region: Box = Box(min=[-0.25, -0.25, 0.0], max=[0.25, 0.25, 0.5])
    material_weights: dict[Literal["opaque", "transparent", "specular"], Annotated[float, Field(ge=0)]] = {
        "opaque": 0.6, "transparent": 0.2, "specular": 0.2,
    }
    depth_noise: DepthNoise = DepthNoise()
    taxel_noise_n: Annotated[float, Field(ge=0)] = 0.01
    taxel_stiffness_n_per_m: PositiveFloat = 2000.0
    dt_s: PositiveFloat = 0.002
    camera_effects: CameraEffects = CameraEffects()
    contact: ContactModel = ContactModel()
    taxels: TaxelModel = TaxelModel()
    perturbation: Perturbation = Perturbation()
    # Noise on the poses the simulated arms report (not on where they are): 0 by default;
    # the calibration benchmark uses 0.3 mm / 0.02 deg (issue 17).
    kinematic_noise: KinematicNoise = KinematicNoise()


class ExplorationConfig(Section):
    """Phase 2, shared active exploration (perception/active.py, docs/exploration.md).

    Gains are in bits of occupancy entropy; costs D(a) are in the same bits, so
    ``gain - cost`` is the net score of an action. Views are cheaper than touches.
    """

    voxel_m: Annotated[float, Field(gt=0.001, le=0.05)] = 0.005
    region_margin_m: Annotated[float, Field(ge=0)] = 0.03  # grid box around the target's extent
    # A target the depth did not see (glass) has no seen height: its box reaches this high (m),
    # the tallest of the categories, and the touches find where it ends.
    unseen_target_height_m: PositiveFloat = 0.35
    # Log-odds per observation (free < 0 < occupied) and the clamp that keeps cells revisable.
    log_odds_free: Annotated[float, Field(lt=0)] = -2.5
    log_odds_occupied: Annotated[float, Field(gt=0)] = 4.0
    log_odds_touch_occupied: Annotated[float, Field(gt=0)] = 6.0
    log_odds_touch_free: Annotated[float, Field(lt=0)] = -4.5
    log_odds_clamp: PositiveFloat = 6.0
    prior_occupancy: Annotated[float, Field(gt=0, lt=1)] = 0.2  # most of the box is free space
    # A camera hit occupies the cells within this many depth-noise sigmas of the return.
    hit_sigmas: PositiveFloat = 2.0
    depth_sigma_0_m: Annotated[float, Field(ge=0)] = 0.0012  # the camera's depth noise, sigma(z) = s0 + k z^2
    depth_sigma_k_per_m: Annotated[float, Field(ge=0)] = 0.0015
    view_stride_px: Annotated[int, Field(ge=1)] = 2  # every n-th pixel row and column integrated
    view_radius_m: PositiveFloat = 0.55
    view_candidates: Annotated[int, Field(ge=1, le=2000)] = 120
    view_elevation_deg: Annotated[list[float], Field(min_length=2, max_length=2)] = [25.0, 80.0]
    touch_grid_m: PositiveFloat = 0.03  # spacing of touch approach lines (the seed's 3 cm grid)
    touch_standoff_m: PositiveFloat = 0.02
    touch_speed_m_s: PositiveFloat = 0.1  # 0.2 mm per 500 Hz period: 0.4 N more per step on the fake taxels
    touch_clearance_m: Annotated[float, Field(ge=0)] = 0.004  # finger body to any other object
    # Energy cost D(a) of one action (bits) and the view gain's weight on a transparent target.
    view_cost: Annotated[float, Field(ge=0)] = 2.0
    touch_cost: Annotated[float, Field(ge=0)] = 10.0
    transparent_view_weight: Annotated[float, Field(ge=0, le=1)] = 0.002
    min_net_gain: float = 5.0  # stop when the best expected gain minus cost falls below this
    budget_views: Annotated[int, Field(ge=0)] = 3
    budget_touches: Annotated[int, Field(ge=0)] = 5
    budget_views_transparent: Annotated[int, Field(ge=0)] = 0
    budget_touches_transparent: Annotated[int, Field(ge=0)] = 20
    # A top view after the touches tells whether one pushed the target unfelt (no taxel crossed
    # tau_f): "flag" records it in the result and the report and goes on; "retry" fails the phase (the
    # supervisor retries it on the target where it now stands, then holds).
    on_target_moved: Literal["flag", "retry"] = "flag"
    score_rays_per_view: Annotated[int, Field(ge=16)] = 900  # virtual beams per view when scoring
    # Gains count each cell's entropy times its weight of belonging to the target's region
    # (perception/target_region.py): 1 in the target segment's box, a Gaussian fall-off of this
    # sigma outside it, 0 on the other objects and the table. False: every cell of the box counts.
    target_weighting: bool = True
    target_falloff_m: PositiveFloat = 0.01
    # active_pose: touches after the budget while the registration stays ambiguous (at most this many).
    pose_touch_budget: Annotated[int, Field(ge=0)] = 5
class TargetSelectorConfig(Section):
    """How the declutter phase finds the target in the top view's colour image.

    ``sim_mask``: the simulated camera's ground-truth mask of the target (sim only);
    ``hsv``: pixels inside [hsv_min, hsv_max] (OpenCV HSV: H 0-179, S and V 0-255);
    ``roi``: pixels inside the box ``roi`` = [u_min, v_min, u_max, v_max] (px);
    ``mask_file``: a PNG mask the size of the image (non-zero = target).
    """

    kind: Literal["sim_mask", "hsv", "roi", "mask_file"] = "sim_mask"
    hsv_min: Vec3 = [0.0, 0.0, 0.0]
    hsv_max: Vec3 = [179.0, 255.0, 255.0]
    roi: Annotated[list[int], Field(min_length=4, max_length=4)] = [0, 0, 0, 0]
    mask_file: str = ""

    @model_validator(mode="after")
    def _complete(self):
        if self.kind == "mask_file" and not self.mask_file:
            raise ValueError("kind 'mask_file' needs mask_file: the path of a PNG mask of the target")
        if self.kind == "roi" and not (self.roi[2] > self.roi[0] and self.roi[3] > self.roi[1]):
            raise ValueError(f"roi={self.roi}: give [u_min, v_min, u_max, v_max] with u_max > u_min, v_max > v_min")
        return self


class DeclutterConfig(Section):
    """Phase 1, declutter (docs/declutter.md): top view, segmentation, graph, actions (m, px, counts).

    ``top_view_eye_m`` / ``top_view_look_at_m``: where the viewer's camera looks from
    and at (world). Segmentation: RANSAC table plane within ``plane_threshold_m``;
    points higher than ``min_height_m`` above it are clustered (neighbours within
    ``cluster_radius_m`` and ``colour_tolerance`` in chromaticity), clusters under
    ``min_cluster_points`` dropped; ``min_unseen_pixels`` of foreign colour without depth make
    an object of unknown height (transparent). Graph: proximity edges under ``finger_clearance_m``,
    overlap edges when footprints share ``min_overlap_area_m2`` and one top is
    ``overlap_height_margin_m`` higher. Actions: a grasp when the object's width along
    the closing axis plus ``grasp_margin_m`` fits ``grasp_max_width_m``; a push of
    ``push_distance_m``; grasped objects go to ``drop_zone_xy_m``. The jaws close with
    ``grasp_force_n`` (N), a shallow pinch of a flat edge with ``pinch_force_n``. At most
    ``action_budget`` actions (retries included) per phase. A target seen to move more than
    ``target_motion_limit_m`` between two top views ends the phase held.
    """

    top_view_eye_m: Vec3 = [0.0, 0.1, 0.65]
    top_view_look_at_m: Vec3 = [0.0, 0.0, 0.0]
    depth_stride: Annotated[int, Field(ge=1, le=8)] = 1
    plane_threshold_m: PositiveFloat = 0.005
    plane_iterations: Annotated[int, Field(ge=10)] = 200
    min_height_m: PositiveFloat = 0.006
    cluster_radius_m: PositiveFloat = 0.008
    colour_tolerance: PositiveFloat = 0.05
    min_cluster_points: Annotated[int, Field(ge=1)] = 40
    min_target_pixels: Annotated[int, Field(ge=1)] = 5
    min_unseen_pixels: Annotated[int, Field(ge=1)] = 150
    transparency_iou_threshold: Annotated[float, Field(gt=0, lt=1)] = 0.5
    finger_clearance_m: PositiveFloat = 0.02
    min_overlap_area_m2: PositiveFloat = 2e-5
    overlap_height_margin_m: PositiveFloat = 0.005
    grasp_max_width_m: PositiveFloat = 0.13
    grasp_margin_m: PositiveFloat = 0.02
    grasp_depth_m: PositiveFloat = 0.025
    grasp_force_n: PositiveFloat = 60.0
    # A flat object's edge pinched shallower than a full grip (a lid on the target, 3 mm): the
    # 2F-140's lowest force. Harder, the pads sink in further than the edge is deep and slide over it.
    pinch_force_n: PositiveFloat = 10.0
    push_distance_m: PositiveFloat = 0.12
    push_height_m: PositiveFloat = 0.015
    approach_height_m: PositiveFloat = 0.12
    drop_zone_xy_m: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.42, -0.22]
    action_budget: Annotated[int, Field(ge=1, le=50)] = 10
    target_motion_limit_m: PositiveFloat = 0.01
    target_selector: TargetSelectorConfig = TargetSelectorConfig()


class CellConfig(Section):
    """The whole cell."""

    name: str = "cell"
    geometry: CellGeometry
    ur5: UR5Config
    panda: PandaConfig
    gripper: GripperConfig
    tactile: Annotated[list[TactileSensorConfig], Field(min_length=1)]
    camera: CameraConfig
    simulation: SimulationConfig = SimulationConfig()
    supervisor: SupervisorConfig = SupervisorConfig()
    exploration: ExplorationConfig = ExplorationConfig()
    declutter: DeclutterConfig = DeclutterConfig()
    operating: OperatingConfig = OperatingConfig()
    calibration: CalibrationConfig = CalibrationConfig()

    @model_validator(mode="after")
    def _pads_fit_fingers(self):
        finger = self.gripper.finger
        for i, sensor in enumerate(self.tactile):
            for j, pad in enumerate(sensor.pads):
                along, across = pad_face_extent(pad.face, finger)
                need_along, need_across = pad.rows * pad.pitch_m, pad.cols * pad.pitch_m
                if need_along > along + 1e-9 or need_across > across + 1e-9:
                    raise ValueError(
                        f"tactile.{i}.pads.{j} ({sensor.name}/{pad.name}): a {pad.rows}x{pad.cols} grid at "
                        f"pitch {pad.pitch_m} m needs {need_along:.4f} x {need_across:.4f} m but the "
                        f"{pad.face} face is {along:.4f} x {across:.4f} m; reduce rows/cols/pitch or enlarge "
                        f"gripper.finger"
                    )
        names = [s.name for s in self.tactile]
        if len(set(names)) != len(names):
            raise ValueError(f"tactile sensor names must be unique, got {names}")
        return self


def pad_face_extent(face: str, finger: FingerGeometry) -> tuple[float, float]:
    """Usable (along rows, along cols) size of a finger face (m)."""
    if face == "tip":
        return finger.width, finger.thickness
    return finger.length, finger.width
