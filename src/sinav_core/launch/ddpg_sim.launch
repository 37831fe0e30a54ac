<launch>
  <!-- Live DDPG against the ROS graph: simulator + costmap + pre-processing + move_base (with the
       subgoal settings fast mode uses) + the DDPG node: mode train runs the training loop of
       `sinav train` through the graph (same run directory, checkpoints, resume, evaluations),
       mode infer runs a policy. Parameters of the node: sinav_core.ros.ddpg_node.LiveParams (an
       empty argument leaves its default). -->
  <arg name="world" default="office"/>
  <arg name="rate" default="1.0"/>
  <arg name="seed" default="0"/>
  <arg name="config" default="table5_2_agent4" doc="agent config name or YAML path"/>
  <arg name="checkpoint" default="" doc="infer: a policy file or `sinav train` checkpoint"/>
  <arg name="give_way" default="false" doc="true for an agent whose config has give_way: move_base gives way to tracked moving obstacles under its subgoals"/>
  <arg name="mode" default="" doc="infer (default) | train"/>
  <arg name="episodes" default=""/>
  <arg name="max_actions" default="" doc="actions per episode (default: the config's)"/>
  <arg name="out" default="" doc="run directory (train: required; infer: episodes.csv)"/>
  <arg name="resume" default="" doc="train: true continues the run in out from its checkpoint"/>
  <arg name="eval_every" default="" doc="train: episodes between noise-free evaluations (default: none)"/>
  <arg name="record" default="false" doc="true: rosbag record the run's topics into the bag file (arg bag)"/>
  <arg name="bag" default="$(env PWD)/ddpg_run.bag" doc="bag file for record:=true"/>
  <arg name="record_options" default="" doc="extra rosbag record options, e.g. --bz2"/>
  <include file="$(find sinav_core)/launch/sim_navigation.launch">
    <arg name="world" value="$(arg world)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="agent" value="$(eval arg('checkpoint') or arg('config'))"/>
    <arg name="nav_profile" value="subgoal"/>
    <arg name="moving_obstacles" value="$(arg give_way)"/>
    <arg name="global_costmap" value="false"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag" value="$(arg bag)"/>
    <arg name="record_options" value="$(arg record_options)"/>
  </include>
  <node pkg="sinav_core" type="ddpg_node" name="sinav_ddpg" output="screen" required="true" clear_params="true">
    <param name="config" value="$(arg config)"/>
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param if="$(eval arg('mode') != '')" name="mode" value="$(arg mode)"/>
    <param if="$(eval arg('episodes') != '')" name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="world" value="$(arg world)"/>
    <param if="$(eval arg('max_actions') != '')" name="max_actions" value="$(arg max_actions)"/>
    <param name="out" value="$(arg out)"/>
    <param if="$(eval arg('resume') != '')" name="resume" value="$(arg resume)"/>
    <param if="$(eval arg('eval_every') != '')" name="eval_every" value="$(arg eval_every)"/>
  </node>
</launch>
