<?xml version="1.0"?>
<!--
  The COLLADA test arm: one file (cuboid_y_up.dae, decimetres, Y up) drawn three times, on
  a still base twice (scaled 2 3 4, and as it is beside it) and once on the moving link,
  so the recording must hold that file once, with three instances.
-->
<robot name="dae_arm">
  <link name="base">
    <visual>
      <geometry><mesh filename="cuboid_y_up.dae" scale="2 3 4"/></geometry>
      <material name="steel"><color rgba="0.6 0.62 0.65 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cuboid_y_up.dae"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="arm">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1.7e-3" iyz="0" izz="1.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cuboid_y_up.dae"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>
