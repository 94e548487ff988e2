<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>i24_redact</name>
  <version>0.1.0</version>
  <description>Privacy (seed App. 7): virtual masks, time-ranged polygons and licence plates redacted before a frame is recorded or published; the redactor node and i24-redact.</description>
  <maintainer email="i24@example.org">i24 team</maintainer>
  <license>MIT</license>

  <exec_depend>i24_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
