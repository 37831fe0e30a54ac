<launch>
  <!-- sinav navigation: local costmap + pre-processing (/sinav/clusters) + move_base-compatible planner (use with a simulator or robot
       that publishes /scan, /sonar_base, /mobile_base_controller/odom and tf). -->
  <arg name="max_vel_x" default="0.6"/>
  <arg name="xy_goal_tolerance" default="0.1"/>
  <arg name="yaw_goal_tolerance" default="0.2"/>
  <arg name="clustering" default="birch" doc="birch | dbscan | meanshift"/>
  <arg name="threshold" default="0.30" doc="occupancy probability threshold of the pre-processing"/>
  <arg name="state_size" default="14" doc="RL state on /sinav/clusters: 14 or 8 (clusters), 2 + sectors"/>
  <arg name="sectors" default="0" doc="0: the thesis' cluster state; 16 for sinav_agent4's sector state"/>
  <node pkg="sinav_core" type="costmap_node" name="local_costmap" output="screen"/>
  <node pkg="sinav_core" type="preprocessing_node" name="preprocessing" output="screen">
    <param name="algorithm" value="$(arg clustering)"/>
    <param name="threshold" value="$(arg threshold)"/>
    <param name="state_size" value="$(arg state_size)"/>
    <param name="sectors" value="$(arg sectors)"/>
  </node>
  <node pkg="sinav_core" type="move_base_node" name="move_base" output="screen">
    <param name="max_vel_x" value="$(arg max_vel_x)"/>
    <param name="xy_goal_tolerance" value="$(arg xy_goal_tolerance)"/>
    <param name="yaw_goal_tolerance" value="$(arg yaw_goal_tolerance)"/>
  </node>
</launch>
