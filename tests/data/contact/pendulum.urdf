<?xml version="1.0"?>
<!-- A pendulum about y through the origin: a 2 kg bob (ball of radius 30 mm) 0.5 m below
     the pivot on a massless rod (bob inertia 1e-3 kg·m² about its centre). -->
<robot name="pendulum">
  <link name="pivot"/>
  <link name="arm">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="2.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.5"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="pivot"/>
    <child link="arm"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
