<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_dmpc</name>
  <version>0.1.0</version>
  <description>Distributed model predictive formation control of a UAV swarm through obstacles, one rclpy process per UAV, with live cooperative-capability metrics (Drones 2025, 9, 366).</description>
  <maintainer email="uav-dmpc@example.org">uav_dmpc developers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>visualization_msgs</depend>
  <depend>uav_dmpc_msgs</depend>

  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosdep has no dependable key for these two: skip them in `rosdep install`
       (skip-keys "python3-casadi python3-rosbags") and install them with pip, see README. -->
  <exec_depend>python3-casadi</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <!-- the interactive report and the Foxglove live view: from pip too (plotly, foxglove-sdk) -->
  <exec_depend>python3-plotly</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
