<?xml version="1.0"?>
<package format="2">
  <name>sinav_core</name>
  <version>0.1.0</version>
  <description>Algorithms of the sinav stack (pre-processing, policies, fusion, DDPG, planner, costmap, evaluation, bags) and their ROS nodes.</description>
  <maintainer email="dev@sinav.invalid">sinav developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>sinav_msgs</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>map_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sinav_sim</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>dynamic_reconfigure</exec_depend>
  <exec_depend>move_base_msgs</exec_depend>
</package>
