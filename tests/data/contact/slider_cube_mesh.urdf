<?xml version="1.0"?>
<!-- slider_sphere.urdf with a 100 mm cube for a ball: its <collision> is unit_cube.obj
     scaled by 0.1, so the contact shape is the mesh's convex hull. -->
<robot name="slider_cube_mesh">
  <link name="ground"/>
  <link name="cube">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="1.7e-3" ixy="0" ixz="0" iyy="1.7e-3" iyz="0" izz="1.7e-3"/>
    </inertial>
    <visual><geometry><mesh filename="unit_cube.obj" scale="0.1 0.1 0.1"/></geometry></visual>
    <collision><geometry><mesh filename="unit_cube.obj" scale="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="ground"/>
    <child link="cube"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="100" velocity="10"/>
  </joint>
</robot>
