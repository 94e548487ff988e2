<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>i24_sim</name>
  <version>0.1.0</version>
  <description>Synthetic scenarios on the I-24 geometry: SUMO traffic, drifting cameras, frames, detections, truth.</description>
  <maintainer email="i24@example.org">i24 team</maintainer>
  <license>MIT</license>

  <exec_depend>i24_msgs_py</exec_depend>
  <exec_depend>i24_calib</exec_depend>
  <exec_depend>i24_redact</exec_depend>
  <exec_depend>i24_i24v</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
