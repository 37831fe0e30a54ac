<?xml version="1.0"?>
<package format="2">
  <name>sinav_sim</name>
  <version>0.1.0</version>
  <description>Minimal ODE-based TIAGo simulator with YAML worlds, moving obstacles, laser, sonars and odometry.</description>
  <maintainer email="dev@sinav.invalid">sinav developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>sinav_msgs</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
</package>
