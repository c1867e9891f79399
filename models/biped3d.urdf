<?xml version="1.0"?>
<!--
  biped3d: canonical 3-D point-foot biped in single support (9 revolute DOF), rooted at the
  stance foot.  Link lengths, masses, CoM offsets and inertias are RABBIT-like values
  (Westervelt, Grizzle, Chevallereau, Choi and Morris, "Feedback Control of Dynamic Bipedal
  Robot Locomotion", CRC Press 2007), extended to 3-D with massless ankle/hip links so that
  the stance ankle (yaw, pitch, roll) and both hips (pitch/roll) are revolute chains.

  Frame convention (the gait code relies on it):
    world = link "ground" = stance-foot frame, X forward, Y left, Z up, gravity -9.81 along Z;
    the stance leg is the LEFT leg; every leg frame has z pointing up the leg (towards the hip);
    q = 0 is standing straight (leg length 0.8 m); stance knee and hip pitch have axis (0 -1 0)
    so positive stance knee angle is flexion; the torso frame sits at the stance hip with the
    pelvis centre at (0, -0.10, 0) and the swing hip at (0, -0.20, 0).
  Coordinate order (= joint order below): q1 stance_ankle_yaw, q2 stance_ankle_pitch,
  q3 stance_ankle_roll, q4 stance_knee, q5 stance_hip_pitch, q6 stance_hip_roll,
  q7 swing_hip_roll, q8 swing_hip_pitch, q9 swing_knee.  Total mass 32.0 kg.
-->
<robot name="biped3d">
  <link name="ground"/>

  <link name="stance_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="stance_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="stance_tibia">
    <inertial>
      <origin xyz="0 0 0.272" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="stance_femur">
    <inertial>
      <origin xyz="0 0 0.237" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="stance_hip_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="0 -0.10 0.20" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="0.20"/>
    </inertial>
  </link>
  <link name="swing_hip_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="swing_femur">
    <inertial>
      <origin xyz="0 0 -0.163" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="swing_tibia">
    <inertial>
      <origin xyz="0 0 -0.128" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <joint name="stance_ankle_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="ground"/>
    <child link="stance_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="stance_ankle_pitch" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="stance_yaw_link"/>
    <child link="stance_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="stance_ankle_roll" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="stance_pitch_link"/>
    <child link="stance_tibia"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="stance_knee" type="revolute">
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <parent link="stance_tibia"/>
    <child link="stance_femur"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="stance_hip_pitch" type="revolute">
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <parent link="stance_femur"/>
    <child link="stance_hip_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="stance_hip_roll" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="stance_hip_link"/>
    <child link="torso"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="swing_hip_roll" type="revolute">
    <origin xyz="0 -0.20 0" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="swing_hip_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="swing_hip_pitch" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="swing_hip_link"/>
    <child link="swing_femur"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
  <joint name="swing_knee" type="revolute">
    <origin xyz="0 0 -0.40" rpy="0 0 0"/>
    <parent link="swing_femur"/>
    <child link="swing_tibia"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="20"/>
  </joint>
</robot>
