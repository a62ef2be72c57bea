<?xml version="1.0"?>
<!--
  A two-link arm for the visual-geometry tests: every URDF geometry kind, meshes from the
  package svasim_test_meshes (tests/data/packages/, which the tests copy elsewhere and put
  on the search path), a robot-level material and per-visual colours.
-->
<robot name="mesh_arm">
  <material name="steel"><color rgba="0.6 0.62 0.65 1"/></material>
  <link name="base">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.04"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2e-4" ixy="0" ixz="0" iyy="3.4e-3" iyz="0" izz="3.4e-3"/>
    </inertial>
    <visual name="shell">
      <origin xyz="0.02 0 0" rpy="0 0 0.3"/>
      <geometry><mesh filename="package://svasim_test_meshes/meshes/tetra.stl" scale="0.1 0.05 0.05"/></geometry>
      <material name="blue"><color rgba="0.1 0.3 0.9 1"/></material>
    </visual>
    <visual name="rod">
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.2"/></geometry>
      <material name="steel"/>
    </visual>
    <visual name="knuckle">
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </visual>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.08 0.01 0" rpy="0 0 0.2"/>
      <mass value="0.6"/>
      <inertia ixx="1.5e-4" ixy="0" ixz="0" iyy="1.4e-3" iyz="0" izz="1.5e-3"/>
    </inertial>
    <visual name="wedge">
      <origin xyz="0 0 0" rpy="0.1 0.2 0.3"/>
      <geometry><mesh filename="package://svasim_test_meshes/meshes/wedge.obj" scale="0.16 0.03 0.03"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 0.8"/></material>
    </visual>
    <visual name="grip">
      <origin xyz="0.17 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.012" length="0.05"/></geometry>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="5"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
