<?xml version="1.0"?>
<!--
  A 7-joint serial chain for benchmarks: axes alternate z (roll-like) and y (pitch-like),
  links 0.12 m long (aluminium tubes, radius 25 mm), masses 1.2 kg down to 0.6 kg, joint
  damping 0.05 N·m·s/rad; uniform cylinders along the local x axis:
  Ixx = m·r²/2, Iyy = Izz = m·(3r² + L²)/12.
  Inertias computed from these numbers with the cylinder formulas above.
  Visuals: each link as its tube (a cylinder along x), alternating colours.
-->
<robot name="chain7">
  <link name="base">
    <visual name="mount">
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="mount_grey"><color rgba="0.35 0.37 0.40 1"/></material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="1.20"/>
      <inertia ixx="3.7500e-04" ixy="0" ixz="0" iyy="1.6275e-03" iyz="0" izz="1.6275e-03"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube1"><color rgba="0.90 0.55 0.15 1"/></material>
    </visual>
  </link>
  <joint name="j1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.000 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="1.10"/>
      <inertia ixx="3.4375e-04" ixy="0" ixz="0" iyy="1.4919e-03" iyz="0" izz="1.4919e-03"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube2"><color rgba="0.20 0.45 0.75 1"/></material>
    </visual>
  </link>
  <joint name="j2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="1.00"/>
      <inertia ixx="3.1250e-04" ixy="0" ixz="0" iyy="1.3563e-03" iyz="0" izz="1.3563e-03"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube3"><color rgba="0.90 0.55 0.15 1"/></material>
    </visual>
  </link>
  <joint name="j3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="0.90"/>
      <inertia ixx="2.8125e-04" ixy="0" ixz="0" iyy="1.2206e-03" iyz="0" izz="1.2206e-03"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube4"><color rgba="0.20 0.45 0.75 1"/></material>
    </visual>
  </link>
  <joint name="j4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="0.80"/>
      <inertia ixx="2.5000e-04" ixy="0" ixz="0" iyy="1.0850e-03" iyz="0" izz="1.0850e-03"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube5"><color rgba="0.90 0.55 0.15 1"/></material>
    </visual>
  </link>
  <joint name="j5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="0.70"/>
      <inertia ixx="2.1875e-04" ixy="0" ixz="0" iyy="9.4938e-04" iyz="0" izz="9.4938e-04"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube6"><color rgba="0.20 0.45 0.75 1"/></material>
    </visual>
  </link>
  <joint name="j6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.060 0 0" rpy="0 0 0"/>
      <mass value="0.60"/>
      <inertia ixx="1.8750e-04" ixy="0" ixz="0" iyy="8.1375e-04" iyz="0" izz="8.1375e-04"/>
    </inertial>
    <visual name="tube">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.12"/></geometry>
      <material name="tube7"><color rgba="0.90 0.55 0.15 1"/></material>
    </visual>
  </link>
  <joint name="j7" type="continuous">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.120 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
</robot>
