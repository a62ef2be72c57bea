<?xml version="1.0"?>
<!--
  arm4: a 4-DOF upper-limb exoskeleton of the ARMin III / ArmeoPower class (3 actuated
  shoulder DOF + elbow flexion; Nef, Guidali, Riener 2009), reduced to its serial chain for
  svasim: a wall-mounted frame with the shoulder centre 1.30 m above the floor, then
    shoulder_abduction  about -x (positive lifts the arm sideways, towards -y: a right arm,
                        x forwards, y towards the body's midline, z up)
    shoulder_flexion    about -y (positive lifts the arm forwards, towards +x)
    shoulder_rotation   about z  (humeral internal/external rotation, along the upper arm)
    elbow_flexion       about -y (positive bends the forearm forwards)
  with the three shoulder axes meeting at the shoulder centre (the anatomical joint centre
  the exoskeleton aligns to). At q = 0 the arm hangs straight down (-z).

  Link lengths follow an adult male (de Leva 1996 means: upper arm 0.282 m, forearm
  0.269 m; the exoskeleton's links are adjustable, set here to 0.30 m and 0.27 m).
  Masses are of the device's moving parts (motor housings, aluminium links, cuffs), not of
  the patient: abduction housing 2.0 kg, flexion housing 1.5 kg, upper-arm link with cuff
  2.2 kg, forearm link with cuff and handle 1.3 kg (robot total 7.0 kg moving).
  Inertias are of uniform solid cylinders, I_axis = m·r²/2, I_across = m·(3r² + L²)/12:
    abduction housing   r 0.05 m, L 0.12 m along x
    flexion housing     r 0.05 m, L 0.12 m along y
    upper-arm link      r 0.04 m, L 0.30 m along -z (centre of mass at mid-length)
    forearm link        r 0.035 m, L 0.27 m along -z (centre of mass at mid-length)
  Joint damping 0.02 N·m·s/rad (bearing friction, lumped); velocity limits 3 rad/s;
  ranges within the ARMin III workspace; effort limits 40 N·m shoulder, 25 N·m elbow.
-->
<robot name="arm4">
  <material name="frame_grey"><color rgba="0.40 0.42 0.45 1"/></material>
  <material name="housing_dark"><color rgba="0.22 0.23 0.26 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.45 0.75 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.55 0.15 1"/></material>
  <material name="cuff_teal"><color rgba="0.15 0.65 0.60 0.9"/></material>

  <!-- The frame: a wall plate on the medial side (+y) of the shoulder, a short post and a
       boom that carries the abduction housing at the shoulder centre (drawn only). -->
  <link name="stand">
    <visual name="wall_plate">
      <origin xyz="0 0.30 1.25" rpy="0 0 0"/>
      <geometry><box size="0.24 0.02 0.50"/></geometry>
      <material name="frame_grey"/>
    </visual>
    <visual name="post">
      <origin xyz="0 0.25 1.30" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.10"/></geometry>
      <material name="frame_grey"/>
    </visual>
    <visual name="boom">
      <origin xyz="0 0.125 1.30" rpy="0 0 0"/>
      <geometry><box size="0.04 0.15 0.04"/></geometry>
      <material name="frame_grey"/>
    </visual>
  </link>

  <link name="abduction_housing">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="2.5000e-03" ixy="0" ixz="0" iyy="3.6500e-03" iyz="0" izz="3.6500e-03"/>
    </inertial>
    <visual name="housing">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="housing_dark"/>
    </visual>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <parent link="stand"/>
    <child link="abduction_housing"/>
    <origin xyz="0 0 1.30" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.35" upper="2.0" effort="40" velocity="3"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>

  <link name="flexion_housing">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="2.7375e-03" ixy="0" ixz="0" iyy="1.8750e-03" iyz="0" izz="2.7375e-03"/>
    </inertial>
    <visual name="housing">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="housing_dark"/>
    </visual>
  </link>
  <joint name="shoulder_flexion" type="revolute">
    <parent link="abduction_housing"/>
    <child link="flexion_housing"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7" upper="2.6" effort="40" velocity="3"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="1.7380e-02" ixy="0" ixz="0" iyy="1.7380e-02" iyz="0" izz="1.7600e-03"/>
    </inertial>
    <visual name="link">
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.30"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual name="cuff">
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="cuff_teal"/>
    </visual>
    <visual name="elbow_housing">
      <origin xyz="0 0 -0.30" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.10"/></geometry>
      <material name="housing_dark"/>
    </visual>
  </link>
  <joint name="shoulder_rotation" type="revolute">
    <parent link="flexion_housing"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="40" velocity="3"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.135" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="8.2956e-03" ixy="0" ixz="0" iyy="8.2956e-03" iyz="0" izz="7.9625e-04"/>
    </inertial>
    <visual name="link">
      <origin xyz="0 0 -0.135" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.27"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual name="cuff">
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="cuff_teal"/>
    </visual>
  </link>
  <joint name="elbow_flexion" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.30" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.3" effort="25" velocity="3"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>

  <!-- The handle the patient grips, welded to the forearm link (its mass is in the
       forearm's 1.3 kg). -->
  <link name="handle">
    <visual name="grip">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.015" length="0.08"/></geometry>
      <material name="housing_dark"/>
    </visual>
  </link>
  <joint name="handle_mount" type="fixed">
    <parent link="forearm"/>
    <child link="handle"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
  </joint>
</robot>
