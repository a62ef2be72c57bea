<?xml version="1.0"?>
<!--
  The bench rig of Wiltsie (MIT 2010, section 3.1), one joint: the SVA output shaft.
  The SVA (motor, gearbox, damper B1) is not part of the URDF: it is the actuator a
  scenario puts on joint "output_shaft". The load of the rig is this link:
    - load inertia Jl = 1e-4 kg·m² about the shaft axis (z). The thesis gives none; this is
      a light shaft and coupling: a 0.2 kg disc of radius 31.6 mm (Izz = m·r²/2), 50 mm long
      (Ixx = Iyy = m·(3r² + L²)/12 = 9.17e-5 kg·m²).
    - the load damper B2 (casing fixed to ground) as <dynamics damping>: B2H of Table 3,
      5.40e-3 N·m·s/rad; scenarios override it with damping_preset = "B2M" etc.
  The axis is vertical and the centre of mass on it, so gravity exerts no torque.
  Visuals: the bench as a base plate and a bearing post under the shaft; the load as its
  disc (radius 31.6 mm, 50 mm) with a red marker on the rim so its rotation shows.
-->
<robot name="sva_bench">
  <material name="bench_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <link name="bench">
    <visual name="plate">
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.20 0.20 0.01"/></geometry>
      <material name="bench_grey"/>
    </visual>
    <visual name="post">
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.055"/></geometry>
      <material name="bench_grey"/>
    </visual>
  </link>
  <link name="load">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="9.1667e-5" ixy="0" ixz="0" iyy="9.1667e-5" iyz="0" izz="1.0e-4"/>
    </inertial>
    <visual name="disc">
      <geometry><cylinder radius="0.0316" length="0.05"/></geometry>
      <material name="aluminium"><color rgba="0.78 0.80 0.84 1"/></material>
    </visual>
    <visual name="marker">
      <origin xyz="0.028 0 0.026" rpy="0 0 0"/>
      <geometry><box size="0.008 0.008 0.004"/></geometry>
      <material name="red"><color rgba="0.85 0.15 0.12 1"/></material>
    </visual>
  </link>
  <joint name="output_shaft" type="continuous">
    <parent link="bench"/>
    <child link="load"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.82" velocity="15.2"/>
    <dynamics damping="5.40e-3" friction="0"/>
  </joint>
</robot>
