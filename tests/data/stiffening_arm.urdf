<?xml version="1.0"?>
<!--
  A planar two-link arm whose elbow motion stiffens as the elbow stretches out: a light
  upper arm (0.1 kg) on a free shoulder and the forearm's 1 kg at its far end (0.3 m from
  the elbow, 1e-4 kg·m² about its centre). With the shoulder free, the elbow's effective
  inertia is M22 − M12²/M11: 0.046 kg·m² folded at 90°, 6e-4 kg·m² stretched out, so an
  SVA on the elbow has a damper mode 4 to 40 times faster there (tests/it/dopri5.rs).
  Joints about y; the tests run it without gravity.
-->
<robot name="stiffening_arm">
  <link name="base"/>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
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
