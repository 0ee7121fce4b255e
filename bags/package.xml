<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lgrhp_bags</name>
  <version>0.1.0</version>
  <description>MCAP bags of LG-RHP runs: the recorder and player nodes and the bag reader and writer.</description>
  <maintainer email="lgrhp@example.org">LG-RHP developers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>lgrhp_ros</depend>
  <depend>lgrhp_msgs</depend>
  <depend>rclpy</depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
