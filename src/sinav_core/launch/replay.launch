<launch>
  <!-- ROS-mode replay: plays a recorded run's inputs (sensors, odometry, tf, events, goals, user
       commands, tracks) through rosbag play, with its clock, into the costmap, pre-processing and
       shared-intelligence nodes, and records the run's topics (their outputs with the played inputs)
       into $(arg out). Then `sinav bag replay OUT` compares each node with the library from the
       inputs it had, and `sinav bag replay BAG` with the against option compares the two
       recordings (docs/bags.md). Ends when the bag has been played. -->
  <arg name="bag" doc="the recorded run to play"/>
  <arg name="out" doc="the bag to record the nodes' outputs into"/>
  <arg name="rl" default="$(find sinav_core)/models/sinav_agent4.pt" doc="none, or the DDPG policy of the SI node"/>
  <arg name="rate" default="1.0" doc="rosbag play rate"/>
  <arg name="moving_horizon" default="0.0" doc="the SI node's moving_horizon: the run's (2.0 for a run that avoided tracked movers)"/>
  <arg name="delay" default="8" doc="seconds to wait before playing, so that every node has subscribed (the SI node
       loads torch and its policy first)"/>
  <arg name="play" default="true" doc="false: start the nodes only (play the bag yourself)"/>
  <arg name="topics" default="/scan /sonar_base /mobile_base_controller/odom /tf /tf_static /sinav/event /sinav/goal /sinav/user_command /sinav/tracks"
       doc="the inputs played (sinav_core.bags.replay.PLAYED_TOPICS)"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="sinav_core" type="costmap_node" name="local_costmap" output="screen">
    <param name="global_costmap" value="false"/>
  </node>
  <node pkg="sinav_core" type="preprocessing_node" name="preprocessing" output="screen"/>
  <node pkg="sinav_core" type="si_node" name="shared_intelligence" output="screen">
    <param name="policy" value="$(arg rl)"/>
    <param name="moving_horizon" value="$(arg moving_horizon)"/>
  </node>
  <node pkg="sinav_core" type="record_run" name="record_run" output="screen" args="$(arg out)"/>
  <node if="$(arg play)" pkg="rosbag" type="play" name="play" output="screen" required="true"
        args="--clock --delay $(arg delay) --rate $(arg rate) $(arg bag) --topics $(arg topics)"/>
</launch>
