<!-- Prismatic joint 'slide' has lower limit 0.2 above upper limit 0.1. -->
<robot name="broken_arm">
  <link name="base"/>
  <link name="carriage">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="carriage"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2" upper="0.1" effort="50" velocity="0.5"/>
    <dynamics damping="0.1" friction="0.02"/>
  </joint>
</robot>
