<?xml version="1.0"?>
<!--
  A planar two-link arm swinging in the vertical x-z plane (joints about y, gravity -z):
  two uniform aluminium-like rods 0.3 m long, 1 kg, radius 20 mm. Used to check the
  multibody against an independent integration of its equations of motion.
  Rod along x: Ixx = m·r²/2 = 2e-4, Iyy = Izz = m·(3r² + L²)/12 = 7.6e-3 kg·m².
-->
<robot name="two_link_arm">
  <link name="base"/>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="7.6e-3" iyz="0" izz="7.6e-3"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="7.6e-3" iyz="0" izz="7.6e-3"/>
    </inertial>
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
