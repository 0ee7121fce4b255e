<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lgrhp_core</name>
  <version>0.1.0</version>
  <description>The LG-RHP core (no ROS): the configuration, Talos constants from the model, terrains and contact surfaces, contact-foot frames, the cycle's data types.</description>
  <maintainer email="lgrhp@example.org">LG-RHP developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
