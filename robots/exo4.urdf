<?xml version="1.0"?>
<!--
  A 4-DOF upper-limb exoskeleton for the right arm (the ARMin III / ArmeoPower class,
  Nef, Guidali & Riener 2009: three actuated shoulder DOF + elbow flexion), under gravity. World frame: x
  forward, y left, z up; the shoulder joint centre at the origin; at q = 0 the arm hangs
  straight down (-z). Joint chain and axes (each joint frame = its child link frame):
    shoulder_abduction  about -x (positive lifts the right arm sideways, towards -y)
    shoulder_flexion    about -y (positive swings the arm forward, towards +x)
    shoulder_rotation   about +z (the upper-arm long axis; internal/external rotation)
    elbow               about -y, 0.2832 m below the shoulder (positive flexes the forearm
                        forward); link lengths set to a 1.75 m male (de Leva).
  Inertials (link frames; stated geometry and materials):
    abd_link: aluminium bracket with the flexion drive, 0.40 kg, com (-0.05, 0, 0.03) m,
      principal inertias (box 120 x 80 x 60 mm) Ixx = 0.4*(0.08^2+0.06^2)/12 = 3.3e-4,
      Iyy = 0.4*(0.12^2+0.06^2)/12 = 6.0e-4, Izz = 0.4*(0.12^2+0.08^2)/12 = 6.9e-4 kg.m2.
    flex_link: rotation-drive housing (curved rail), 0.35 kg, com (0, -0.04, -0.03) m,
      box 100 x 60 x 80 mm: Ixx = 0.35*(0.06^2+0.08^2)/12 = 2.9e-4, Iyy = 0.35*(0.1^2+0.08^2)/12
      = 4.8e-4, Izz = 0.35*(0.1^2+0.06^2)/12 = 4.0e-4 kg.m2.
    upper_link: 6061 tube 40 x 20 x 2 mm, 0.2832 m (0.171 kg, com 0.1416 m down), cuff shell
      0.10 kg at 0.1416 m, elbow drive 0.30 kg at the elbow: 0.571 kg, com 0.2159 m down;
      Ixx = Iyy = 4.12e-3 kg.m2 (as rehab_planar2's upper link), Izz = 4.1e-4 kg.m2.
    fore_link: tube 0.2703 m, cuff shell, handle: 0.313 kg, com 0.1566 m down;
      Ixx = Iyy = 1.75e-3, Izz = 2.8e-4 kg.m2.
  Collisions (for body contact): each arm tube as a capsule of radius 20 mm, 80 mm lateral
  of the arm axis (-y: outside a right arm's upper-arm and forearm capsules), its caps
  short of the joints.
  Limits: abduction -20..120 deg, flexion -45..150 deg, rotation -50..90 deg, elbow
  -10..160 deg; bearing damping 0.005 N.m.s/rad.
-->
<robot name="exo4">
  <link name="base"/>
  <link name="abd_link">
    <inertial>
      <origin xyz="-0.05 0 0.03" rpy="0 0 0"/>
      <mass value="0.40"/>
      <inertia ixx="3.3e-4" ixy="0" ixz="0" iyy="6.0e-4" iyz="0" izz="6.9e-4"/>
    </inertial>
  </link>
  <link name="flex_link">
    <inertial>
      <origin xyz="0 -0.04 -0.03" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="2.9e-4" ixy="0" ixz="0" iyy="4.8e-4" iyz="0" izz="4.0e-4"/>
    </inertial>
  </link>
  <link name="upper_link">
    <inertial>
      <origin xyz="0 0 -0.2159" rpy="0 0 0"/>
      <mass value="0.571"/>
      <inertia ixx="4.12e-3" ixy="0" ixz="0" iyy="4.12e-3" iyz="0" izz="4.1e-4"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.08 -0.1416" rpy="0 0 0"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="fore_link">
    <inertial>
      <origin xyz="0 0 -0.1566" rpy="0 0 0"/>
      <mass value="0.313"/>
      <inertia ixx="1.75e-3" ixy="0" ixz="0" iyy="1.75e-3" iyz="0" izz="2.8e-4"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.08 -0.1352" rpy="0 0 0"/>
      <geometry><capsule radius="0.02" length="0.19"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <parent link="base"/>
    <child link="abd_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.3491" upper="2.0944" effort="40" velocity="10"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <joint name="shoulder_flexion" type="revolute">
    <parent link="abd_link"/>
    <child link="flex_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7854" upper="2.618" effort="40" velocity="10"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <joint name="shoulder_rotation" type="revolute">
    <parent link="flex_link"/>
    <child link="upper_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8727" upper="1.5708" effort="40" velocity="10"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_link"/>
    <child link="fore_link"/>
    <origin xyz="0 0 -0.2832" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1745" upper="2.7925" effort="40" velocity="10"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
</robot>
