<launch>
  <!-- The simulator with sinav navigation on top: send goals with actionlib (move_base),
       `rostopic pub /move_base_simple/goal ...` or `rosrun sinav_core send_goal X Y`. -->
  <arg name="world" default="static_1"/>
  <arg name="rate" default="1.0"/>
  <arg name="seed" default="0"/>
  <arg name="state_size" default="" doc="RL state size (see navigation.launch)"/>
  <arg name="sectors" default="" doc="sector state (see navigation.launch)"/>
  <arg name="movers" default="" doc="tracked moving obstacles in the state (see navigation.launch)"/>
  <arg name="nav_profile" default="" doc="move_base's settings (see navigation.launch)"/>
  <arg name="moving_obstacles" default="" doc="move_base gives way to tracked moving obstacles (see navigation.launch)"/>
  <arg name="agent" default="" doc="the agent whose state the pre-processing publishes (see navigation.launch)"/>
  <arg name="global_costmap" default="true" doc="run the global costmap (see navigation.launch)"/>
  <arg name="localization" default="fake_localization" doc="source of map -> odom (see sinav_sim's sim.launch)"/>
  <arg name="params" default="" doc="a YAML file of navigation parameters loaded into /move_base (see navigation.launch)"/>
  <arg name="record" default="false" doc="true: rosbag record the run's topics (sinav_core.bags.topics) into the bag file (arg bag)"/>
  <arg name="bag" default="$(env PWD)/sinav_run.bag" doc="bag file for record:=true"/>
  <arg name="record_options" default="" doc="extra rosbag record options, e.g. --bz2"/>
  <include file="$(find sinav_sim)/launch/sim.launch">
    <arg name="world" value="$(arg world)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="localization" value="$(arg localization)"/>
  </include>
  <include file="$(find sinav_core)/launch/navigation.launch">
    <arg name="state_size" value="$(arg state_size)"/>
    <arg name="sectors" value="$(arg sectors)"/>
    <arg name="movers" value="$(arg movers)"/>
    <arg name="nav_profile" value="$(arg nav_profile)"/>
    <arg name="moving_obstacles" value="$(arg moving_obstacles)"/>
    <arg name="agent" value="$(arg agent)"/>
    <arg name="params" value="$(arg params)"/>
    <arg name="global_costmap" value="$(arg global_costmap)"/>
  </include>
  <node if="$(arg record)" pkg="sinav_core" type="record_run" name="record_run" output="screen"
        args="$(arg bag) $(arg record_options)"/>
</launch>
