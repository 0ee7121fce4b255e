<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lgrhp_oracle</name>
  <version>0.1.0</version>
  <description>The learned oracle of LG-RHP (local objectives from the terrain and the state) and the oracle node.</description>
  <maintainer email="lgrhp@example.org">LG-RHP developers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>lgrhp_core</depend>
  <depend>lgrhp_ros</depend>
  <depend>lgrhp_msgs</depend>
  <depend>rclpy</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
