<launch>
  <!-- Live DDPG against the ROS graph: simulator + costmap + pre-processing + move_base + the DDPG
       node with its episode manager (mode infer or train, same learning code as `sinav train`). -->
  <arg name="world" default="office"/>
  <arg name="rate" default="1.0"/>
  <arg name="seed" default="0"/>
  <arg name="config" default="table5_2_agent4" doc="agent config name or YAML path"/>
  <arg name="state_size" default="14" doc="the config's state_size (sinav_agent4: 18)"/>
  <arg name="sectors" default="0" doc="the config's sectors (sinav_agent4: 16)"/>
  <arg name="checkpoint" default="" doc="checkpoint.pt of `sinav train` (empty: fresh networks)"/>
  <arg name="mode" default="infer" doc="infer | train"/>
  <arg name="episodes" default="10"/>
  <arg name="max_actions" default="70"/>
  <arg name="out" default="" doc="directory for episodes.csv (and checkpoint.pt when training)"/>
  <arg name="bag" default="$(env PWD)/ddpg_run.bag" doc="bag file for record:=true"/>
  <arg name="record" default="false" doc="true: rosbag record the run's topics into $(arg bag)"/>
  <arg name="record_options" default="" doc="extra rosbag record options, e.g. --bz2"/>
  <include file="$(find sinav_core)/launch/sim_navigation.launch">
    <arg name="world" value="$(arg world)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="state_size" value="$(arg state_size)"/>
    <arg name="sectors" value="$(arg sectors)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag" value="$(arg bag)"/>
    <arg name="record_options" value="$(arg record_options)"/>
  </include>
  <node pkg="sinav_core" type="ddpg_node" name="sinav_ddpg" output="screen" required="true">
    <param name="config" value="$(arg config)"/>
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="world" value="$(arg world)"/>
    <param name="max_actions" value="$(arg max_actions)"/>
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
