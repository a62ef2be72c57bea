<?xml version="1.0"?>
<!-- A tiny ROS-style package holding the test meshes: found by its <name> (or by the
     folder's name) on --package-path / ROS_PACKAGE_PATH. -->
<package format="2">
  <name>svasim_test_meshes</name>
  <version>0.0.1</version>
  <description>Meshes for svasim's package:// tests</description>
  <maintainer email="dev@example.org">svasim</maintainer>
  <license>MIT</license>
</package>
