<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lgrhp_sim</name>
  <version>0.1.0</version>
  <description>The LG-RHP world: terrain publisher, the MuJoCo Talos simulator and the 3D scene (Foxglove).</description>
  <maintainer email="lgrhp@example.org">LG-RHP developers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>lgrhp_core</depend>
  <depend>lgrhp_ros</depend>
  <depend>lgrhp_msgs</depend>
  <depend>rclpy</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>visualization_msgs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-mujoco</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
