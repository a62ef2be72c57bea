<?xml version="1.0"?>
<!--
  A planar 2-DOF shoulder-elbow rehabilitation exoskeleton moving in the horizontal plane
  (the KINARM-exoskeleton / MIT-MANUS class of planar arm trainers): shoulder
  horizontal flexion and elbow flexion, both about the vertical world axis +z; gravity
  (-z) acts along the joint axes and does no work. The links run along +x at q = 0 and are
  set to the de Leva segment lengths of a 1.75 m male (upper arm 0.2832 m, forearm
  0.2703 m), as an adjustable exoskeleton would be. The shoulder drive sits on the fixed
  base; the elbow drive rides on the upper link at the elbow.

  Geometry and materials (inertias by the parallel-axis theorem, link frame at the joint):
  upper_link: 6061 aluminium rectangular tube 40 x 20 x 2 mm (224 mm2, 0.605 kg/m),
    0.2832 m -> 0.171 kg at 0.1416 m; upper-arm cuff shell 0.10 kg at 0.1416 m; elbow drive
    (motor, gearhead, damper, housing) 0.30 kg, a 30 mm radius cylinder at 0.2832 m.
    m = 0.571 kg, com x = 0.2159 m; Izz = tube 1.143e-3 + 0.171*0.0743^2 + cuff 0.10*0.0743^2
    + drive (0.3*0.03^2/2 + 0.3*0.0673^2) = 4.12e-3 kg.m2; Iyy ~ Izz; Ixx (about the tube
    axis) = 4.1e-4 kg.m2 (tube 2.9e-5, cuff shell as a 50 mm ring 2.5e-4, drive 1.35e-4).
  fore_link: the same tube, 0.2703 m -> 0.163 kg at 0.1352 m; forearm cuff shell 0.10 kg at
    0.1352 m; handle 0.05 kg at 0.2703 m. m = 0.313 kg, com x = 0.1566 m;
    Izz = 9.9e-4 + 0.163*0.0214^2 + 0.10*0.0214^2 + 0.05*0.1137^2 = 1.75e-3 kg.m2;
    Ixx = 2.8e-4 kg.m2.
  Collisions (for body contact): each link's tube as a capsule of radius 20 mm (the
  tube's half width) along it, its caps short of the joints.
  Limits: hard stops beyond the anatomical range (shoulder -40..135 deg, elbow -10..160 deg);
  bearing damping 0.005 N.m.s/rad.
-->
<robot name="rehab_planar2">
  <link name="base"/>
  <link name="upper_link">
    <inertial>
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <mass value="0.571"/>
      <inertia ixx="4.1e-4" ixy="0" ixz="0" iyy="4.12e-3" iyz="0" izz="4.12e-3"/>
    </inertial>
    <collision>
      <origin xyz="0.1416 0 0" rpy="0 1.5708 0"/>
      <geometry><capsule radius="0.02" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="fore_link">
    <inertial>
      <origin xyz="0.1566 0 0" rpy="0 0 0"/>
      <mass value="0.313"/>
      <inertia ixx="2.8e-4" ixy="0" ixz="0" iyy="1.75e-3" iyz="0" izz="1.75e-3"/>
    </inertial>
    <collision>
      <origin xyz="0.1452 0 0" rpy="0 1.5708 0"/>
      <geometry><capsule radius="0.02" length="0.21"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6981" upper="2.3562" effort="10" velocity="15"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_link"/>
    <child link="fore_link"/>
    <origin xyz="0.2832 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.1745" upper="2.7925" effort="10" velocity="15"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
</robot>
