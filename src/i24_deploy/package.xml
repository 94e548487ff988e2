<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>i24_deploy</name>
  <version>0.1.0</version>
  <description>The graph across hosts: deployment files (cameras to hosts, road segments to tracker shards), i24-deploy, and a generator from the instrument's host assignment.</description>
  <maintainer email="i24@example.org">i24 team</maintainer>
  <license>MIT</license>

  <exec_depend>i24_msgs_py</exec_depend>
  <exec_depend>i24_calib</exec_depend>
  <exec_depend>i24_track</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
