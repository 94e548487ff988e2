<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>i24_web</name>
  <version>0.1.0</version>
  <description>A browser view of the running graph: the road with every track, the time-space diagram, the nodes' health (i24-web).</description>
  <maintainer email="i24@example.org">i24 team</maintainer>
  <license>MIT</license>

  <exec_depend>i24_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
