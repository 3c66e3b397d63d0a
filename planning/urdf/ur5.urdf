<?xml version="1.0"?>
<!--
  UR5 (CB3 / e-Series kinematics), written for the cell from Universal Robots' published
  standard DH parameters:
      d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823,
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0].
  Each link frame sits at the DH frame i-1 origin, rotated by joint i about z, so that joint i
  is a plain z rotation and the fixed part Tz(d) Tx(a) Rx(alpha) of DH link i becomes the
  origin of joint i+1. Root link `base` IS the controller's base frame (the DH base), so
  fk(tool0) equals the TCP pose RTDE reports with a zero TCP offset. (ur_description's
  base_link is this frame rotated by pi about z; it is deliberately not used.)
  Collision shapes are primitive cylinders sized a little larger than the real housings.
  Limits: +-2 pi rad, pi rad/s on every joint (UR5 datasheet); effort from the datasheet
  (150 N m shoulder/elbow, 28 N m wrists).
-->
<robot name="ur5">
  <link name="base">
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.08"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150"/>
  </joint>

  <link name="shoulder_link">
    <!-- pan actuator column up to the shoulder axis at z = d1 -->
    <collision>
      <origin xyz="0 0 0.089159" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.089159" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150"/>
  </joint>

  <link name="upper_arm_link">
    <!-- z is the shoulder axis; the physical arm runs 0.136 m along it (shoulder offset) -->
    <collision>
      <origin xyz="0 0 0.136" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2125 0 0.136" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.305"/></geometry>
    </collision>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150"/>
  </joint>

  <link name="forearm_link">
    <!-- elbow housing around the elbow axis, forearm tube 0.016 m along it (0.136 - 0.1197) -->
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.15"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.196 0 0.016" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
    </collision>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>

  <link name="wrist_1_link">
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.13"/></geometry>
    </collision>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.10915" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>

  <link name="wrist_2_link">
    <collision>
      <origin xyz="0 0 0.0025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.095"/></geometry>
    </collision>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>

  <link name="wrist_3_link">
    <!-- wrist 3 housing up to the tool flange at z = d6 -->
    <collision>
      <origin xyz="0 0 0.02115" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1223"/></geometry>
    </collision>
  </link>

  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0823" rpy="0 0 0"/>
  </joint>

  <link name="tool0"/>
</robot>
