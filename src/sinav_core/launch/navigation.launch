<launch>
  <!-- sinav navigation: local and global costmaps + pre-processing (/sinav/clusters) + move_base-compatible planner (use with a
       simulator or robot that publishes /scan, /sonar_base, /mobile_base_controller/odom and tf). Parameters live where
       move_base's do: /move_base/local_costmap/*, /move_base/global_costmap/*, the planner's /move_base/* (arg params: a
       YAML file loaded there). -->
  <!-- Empty: the node's own default (move_base: of its ~profile, sinav_core.planner.NAV_PROFILES;
       pre-processing: sinav_core.preprocessing.ClusterParams and StateParams). -->
  <arg name="max_vel_x" default="" doc="[m/s]"/>
  <arg name="xy_goal_tolerance" default="" doc="[m]"/>
  <arg name="yaw_goal_tolerance" default="" doc="[rad]"/>
  <arg name="clustering" default="" doc="birch | dbscan | meanshift"/>
  <arg name="threshold" default="" doc="occupancy probability threshold of the pre-processing"/>
  <arg name="agent" default="" doc="a policy / checkpoint file or agent config: the pre-processing publishes its state (sets the next three)"/>
  <arg name="state_size" default="" doc="RL state on /sinav/clusters: 14 or 8 (clusters), 2 + sectors; + 4 x movers"/>
  <arg name="sectors" default="" doc="0: the thesis' cluster state; 16 for sinav_agent4's sector state"/>
  <arg name="movers" default="" doc="N > 0: the N nearest tracked moving obstacles' offsets and velocities appended to the state (from /sinav/tracks)"/>
  <arg name="nav_profile" default="" doc="move_base's settings: default, local (short-lived goals inside the local window: the SI subgoals) or subgoal (the DDPG agent's short subgoals)"/>
  <arg name="tracking" default="true" doc="run the obstacle tracker (/sinav/tracks, /sinav/tracks/markers)"/>
  <arg name="moving_obstacles" default="" doc="true | false: move_base gives way to the tracked moving obstacles (default: its profile's)"/>
  <arg name="global_costmap" default="true" doc="run the global costmap (move_base plans on the local window without it)"/>
  <arg name="params" default="" doc="a YAML file of parameters loaded into /move_base (local_costmap:, global_costmap:, planner names)"/>
  <rosparam if="$(eval arg('params') != '')" command="load" file="$(arg params)" ns="/move_base"/>
  <node pkg="sinav_core" type="costmap_node" name="local_costmap" output="screen">
    <param name="global_costmap" value="$(arg global_costmap)"/>
  </node>
  <node if="$(arg tracking)" pkg="sinav_core" type="tracker_node" name="obstacle_tracker" output="screen"/>
  <node pkg="sinav_core" type="preprocessing_node" name="preprocessing" output="screen" clear_params="true">
    <param if="$(eval arg('clustering') != '')" name="algorithm" value="$(arg clustering)"/>
    <param if="$(eval arg('threshold') != '')" name="threshold" value="$(arg threshold)"/>
    <param name="agent" value="$(arg agent)"/>
    <param if="$(eval arg('state_size') != '')" name="state_size" value="$(arg state_size)"/>
    <param if="$(eval arg('sectors') != '')" name="sectors" value="$(arg sectors)"/>
    <param if="$(eval arg('movers') != '')" name="movers" value="$(arg movers)"/>
  </node>
  <node pkg="sinav_core" type="move_base_node" name="move_base" output="screen" clear_params="true">
    <param if="$(eval arg('nav_profile') != '')" name="profile" value="$(arg nav_profile)"/>
    <param if="$(eval arg('max_vel_x') != '')" name="max_vel_x" value="$(arg max_vel_x)"/>
    <param if="$(eval arg('xy_goal_tolerance') != '')" name="xy_goal_tolerance" value="$(arg xy_goal_tolerance)"/>
    <param if="$(eval arg('yaw_goal_tolerance') != '')" name="yaw_goal_tolerance" value="$(arg yaw_goal_tolerance)"/>
    <param if="$(eval arg('moving_obstacles') != '')" name="moving_obstacles" value="$(arg moving_obstacles)"/>
  </node>
</launch>
