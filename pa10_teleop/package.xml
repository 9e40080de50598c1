<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pa10_teleop</name>
  <version>0.1.0</version>
  <description>Phantom Omni (Geomagic Touch) teleoperation of the PA10: the teleop bridge and an Omni simulator.</description>
  <maintainer email="pa10-suite@example.org">PA10 suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>pa10_msgs_py</exec_depend>
  <exec_depend>pa10_kinematics</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
