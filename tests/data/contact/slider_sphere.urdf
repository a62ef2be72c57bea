<?xml version="1.0"?>
<!-- A 1 kg ball of radius 50 mm on a frictionless vertical slider: the contact tests' falling
     sphere (a free body is a tree root, so the fall is a prismatic joint along z). -->
<robot name="slider_sphere">
  <link name="ground"/>
  <link name="ball">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual><geometry><sphere radius="0.05"/></geometry></visual>
    <collision><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="ground"/>
    <child link="ball"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="100" velocity="10"/>
  </joint>
</robot>
