# The simulated cell: the same geometry as config/cell.yaml, every device simulated.
name: sim-cell
geometry:
  table: {size_xy: [1.2, 0.9], thickness: 0.04}
  # The UR5 stands on the -y side and the Panda on the +y side, both facing the table centre.
  T_world_ur5_base: {xyz: [0.0, -0.52, 0.0], rpy: [0.0, 0.0, 1.5707963267948966]}
  T_world_panda_base: {xyz: [0.0, 0.60, 0.0], rpy: [0.0, 0.0, -1.5707963267948966]}
ur5:
  host: 127.0.0.2
  # The simulated arm is a UR5e (e-Series, 500 Hz RTDE): the fake controller's default model, so the
  # 2 ms servo loop is exercised. The seed cell's real arm is a CB3 UR5 (config/cell.yaml).
  model: ur5e
  rtde_frequency_hz: 500
  joint_limits:
    q_min: [-6.2831, -6.2831, -3.1415, -6.2831, -6.2831, -6.2831]
    q_max: [6.2831, 6.2831, 3.1415, 6.2831, 6.2831, 6.2831]
    dq_max: [3.1415, 3.1415, 3.1415, 3.1415, 3.1415, 3.1415]
    # UR publishes no acceleration or jerk limits: conservative values, well below what
    # the controller accepts, so that planned motion never trips a protective stop.
    ddq_max: [4.0, 4.0, 4.0, 6.0, 6.0, 6.0]
    dddq_max: [40.0, 40.0, 40.0, 60.0, 60.0, 60.0]
  workspace: {min: [-0.6, -0.6, -0.005], max: [0.6, 0.45, 0.8]}
  max_tcp_speed_m_s: 0.25
  max_contact_force_n: 15.0
  # The fake controller shares this host's cores with the supervisor, the simulated world and its
  # fakes: a 50 ms liveness limit and a 100 ms RTDE watchdog (the real cell's) trip on scheduling
  # alone under load.
  liveness_timeout_s: 0.5
  watchdog_min_frequency_hz: 2.0
panda:
  robot_ip: 172.16.0.2
  bridge_endpoint: tcp/127.0.0.1:7447
  key_prefix: cell/panda
  state_rate_hz: 200
  # The simulated bridge shares this host's cores with the supervisor (the reconstruction network
  # takes both for a moment): a state is stale after 1 s here, 0.25 s on the real cell.
  state_timeout_s: 1.0
  joint_limits:
    q_min: [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
    q_max: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
    dq_max: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
    ddq_max: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
    dddq_max: [7500, 3750, 5000, 6250, 7500, 10000, 10000]
  workspace: {min: [-0.6, -0.45, 0.05], max: [0.6, 0.7, 1.0]}
  # Camera optical frame (x right, y down, z forward) on the flange, looking along flange z.
  T_flange_camera: {xyz: [0.0, 0.06, 0.045], rpy: [0.0, 0.0, 0.0]}
gripper:
  port: sim
  stroke_m: 0.140
  finger: {length: 0.065, width: 0.032, thickness: 0.014}
  finger_root_z_m: 0.16
  # The fake Robotiq answers from the supervisor's own process (it moves the simulated jaws):
  # a reply can wait for the interpreter for longer than the real gripper's 0.1 s.
  modbus_timeout_s: 0.5
tactile:
  - name: xela
    kind: xela
    transport: sim
    finger: left
    rate_hz: 100
    # The simulated cell's tactile fakes stream from the supervisor's own process (world queries
    # of ms each): a touch allows frames 250 ms old before it stops (the real cell: 3 periods).
    stale_periods: 25
    pads:
      - {name: outer, face: outer, rows: 6, cols: 4, pitch_m: 0.0047}
      - {name: inner, face: inner, rows: 4, cols: 4, pitch_m: 0.0047}
      - {name: tip, face: tip, rows: 6, cols: 1, pitch_m: 0.0047}
  - name: contactile
    kind: contactile
    transport: sim
    finger: right
    rate_hz: 1000
    stale_periods: 250  # 250 ms, as the XELA above
    pads:
      - {name: outer, face: outer, rows: 3, cols: 3, pitch_m: 0.0065}
      - {name: inner, face: inner, rows: 3, cols: 3, pitch_m: 0.0065}
camera:
  kind: sim
  # Azure Kinect WFOV 2x2-binned depth mode, colour registered to depth. Its operating
  # range starts at 0.25 m: views from the 0.55 m hemisphere put object tops 0.3-0.5 m
  # from the camera, inside NFOV's 0.5 m blind zone.
  depth_mode: wfov_2x2binned
  # Brown-Conrady k1, k2, p1, p2, k3 of a wide-angle lens (the sim renders through it).
  intrinsics: {width: 512, height: 512, fx: 252.4, fy: 252.5, cx: 257.3, cy: 258.8,
               distortion: [0.08, -0.04, 0.0004, -0.0003, 0.006]}
  depth_scale: 1000.0
  depth_min_m: 0.25
  depth_max_m: 2.88
  fps: 30
simulation:
  seed: 0
  target_category: any
  clutter_count: 8
  resting_on_target: 1
  leaning_on_target: 1
operating:
  # `cell status --follow` / `cell hold` from another terminal on this host (docs/operating.md);
  # plain TCP on loopback only: the real cell uses tls/ endpoints with `cell certs` certificates.
  enabled: true
  listen: ["tcp/127.0.0.1:7460"]
