<?xml version="1.0"?>
<!-- Kinova JACO2 6-DOF arm, non-spherical wrist (j2n6s300), from Kinova's kinova-ros
     kinova_description (BSD 3-clause: ../LICENSE, the kinova-ros repository's), git 924781d3dfe2.
     Expanded by hand from urdf/j2n6s300.xacro, kinova_common.xacro and kinova_inertial.xacro:
     the same links, joints (origins, axes, limits) and inertials; left out are the world
     link, the Gazebo and transmission elements, and the 3-finger hand and its fingers
     (hand_3finger.dae alone is 2.3 MB): link 6 keeps the hand's inertial (0.99 kg) and its
     ring, so the dynamics are those of the arm with its hand. The collision meshes are the
     visual ones in the original and are left out (svasim draws visuals; contact is off).
     Mesh URIs are the original package:// ones; the folder holds package.xml, so they
     resolve above this file with no search path. -->
<robot name="j2n6s300">
  <link name="j2n6s300_link_base">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/base.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <inertial>
      <mass value="0.46784"/>
      <origin xyz="0 0 0.1255" rpy="0 0 0"/>
      <inertia ixx="0.0009512708616" ixy="0" ixz="0" iyy="0.0009512708616" iyz="0" izz="0.000374272"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_1">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/shoulder.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_big.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.7477"/>
      <origin xyz="0 -0.002 -0.0605" rpy="0 0 0"/>
      <inertia ixx="0.001520317252" ixy="0" ixz="0" iyy="0.001520317252" iyz="0" izz="0.00059816"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_2">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/arm.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_big.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.99"/>
      <origin xyz="0 -0.2065 -0.01" rpy="0 0 0"/>
      <inertia ixx="0.01050220799" ixy="0" ixz="0" iyy="0.000792" iyz="0" izz="0.01050220799"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_3">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/forearm.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_big.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.6763"/>
      <origin xyz="0 0.081 -0.0086" rpy="0 0 0"/>
      <inertia ixx="0.001420224319" ixy="0" ixz="0" iyy="0.000304335" iyz="0" izz="0.001420224319"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_4">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/wrist.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_small.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.426367"/>
      <origin xyz="0 -0.037 -0.0642" rpy="0 0 0"/>
      <inertia ixx="7.73496906e-05" ixy="0" ixz="0" iyy="7.73496906e-05" iyz="0" izz="0.0001428"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_5">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/wrist.dae"/></geometry>
      <material name="carbon_fiber"><color rgba="0.792156862745098 0.819607843137255 0.933333333333333 1"/></material>
    </visual>
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_small.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.426367"/>
      <origin xyz="0 -0.037 -0.0642" rpy="0 0 0"/>
      <inertia ixx="7.73496906e-05" ixy="0" ixz="0" iyy="7.73496906e-05" iyz="0" izz="0.0001428"/>
    </inertial>
  </link>
  <link name="j2n6s300_link_6">
    <visual>
      <geometry><mesh filename="package://kinova_description/meshes/ring_small.dae"/></geometry>
    </visual>
    <inertial>
      <mass value="0.99"/>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <inertia ixx="0.0003453236187" ixy="0" ixz="0" iyy="0.0003453236187" iyz="0" izz="0.0005816"/>
    </inertial>
  </link>
  <joint name="j2n6s300_joint_1" type="continuous">
    <parent link="j2n6s300_link_base"/>
    <child link="j2n6s300_link_1"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.6283185307"/>
    <origin xyz="0 0 0.15675" rpy="0 3.141592653589793 0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="j2n6s300_joint_2" type="revolute">
    <parent link="j2n6s300_link_1"/>
    <child link="j2n6s300_link_2"/>
    <axis xyz="0 0 1"/>
    <limit effort="80" velocity="0.6283185307" lower="0.8203047484" upper="5.462880559"/>
    <origin xyz="0 0.0016 -0.11875" rpy="-1.5707963267948966 0 3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="j2n6s300_joint_3" type="revolute">
    <parent link="j2n6s300_link_2"/>
    <child link="j2n6s300_link_3"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.6283185307" lower="0.3316125579" upper="5.951572749"/>
    <origin xyz="0 -0.410 0" rpy="0 3.141592653589793 0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="j2n6s300_joint_4" type="continuous">
    <parent link="j2n6s300_link_3"/>
    <child link="j2n6s300_link_4"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.837758041"/>
    <origin xyz="0 0.2073 -0.0114" rpy="-1.5707963267948966 0 3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="j2n6s300_joint_5" type="continuous">
    <parent link="j2n6s300_link_4"/>
    <child link="j2n6s300_link_5"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.837758041"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975511965976 0 3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="j2n6s300_joint_6" type="continuous">
    <parent link="j2n6s300_link_5"/>
    <child link="j2n6s300_link_6"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.837758041"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975511965976 0 3.141592653589793"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
</robot>
