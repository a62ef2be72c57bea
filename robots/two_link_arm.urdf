<?xml version="1.0"?>
<!--
  A planar two-link arm swinging in the vertical x-z plane (joints about y, gravity -z):
  two uniform aluminium-like rods 0.3 m long, 1 kg, radius 20 mm. Used to check the
  multibody against an independent integration of its equations of motion.
  Rod along x: Ixx = m·r²/2 = 2e-4, Iyy = Izz = m·(3r² + L²)/12 = 7.6e-3 kg·m².
  Visuals: each rod as its cylinder (x axis), the joints as spheres, the base as a block.
-->
<robot name="two_link_arm">
  <link name="base">
    <visual name="block">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.05"/></geometry>
      <material name="base_grey"><color rgba="0.35 0.37 0.40 1"/></material>
    </visual>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="7.6e-3" iyz="0" izz="7.6e-3"/>
    </inertial>
    <visual name="rod">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
      <material name="upper_blue"><color rgba="0.20 0.45 0.75 1"/></material>
    </visual>
    <visual name="shoulder_ball">
      <geometry><sphere radius="0.03"/></geometry>
      <material name="joint_dark"><color rgba="0.25 0.25 0.28 1"/></material>
    </visual>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="7.6e-3" iyz="0" izz="7.6e-3"/>
    </inertial>
    <visual name="rod">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
      <material name="fore_orange"><color rgba="0.90 0.55 0.15 1"/></material>
    </visual>
    <visual name="elbow_ball">
      <geometry><sphere radius="0.028"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
