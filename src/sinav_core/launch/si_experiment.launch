<launch>
  <!-- Shared intelligence: simulator + local costmap + pre-processing + move_base + the
       shared-intelligence node + a user. user:=keyboard reads the arrow keys (or a/d) in this
       terminal; user:=simulated visits the world's targets by itself. rl:=none for SI alone, or a
       DDPG policy file for SI+RL (default: the shipped policy). Parameters of the fusion:
       docs/shared_intelligence.md (any field of SIParams can be set as a param of the si node). -->
  <arg name="world" default="si_experiment"/>
  <arg name="user" default="simulated" doc="keyboard | simulated"/>
  <arg name="rl" default="$(find sinav_core)/models/sinav_agent4.pt" doc="none, or a DDPG policy / checkpoint file"/>
  <arg name="rate" default="1.0" doc="simulator real-time factor"/>
  <arg name="seed" default="0"/>
  <arg name="accuracy" default="1.0" doc="simulated user: probability of the intended side"/>
  <arg name="moving_obstacles" default="false"
       doc="true: the SI avoids where tracked moving obstacles will be (moving_horizon 2 s) and move_base gives way to them"/>
  <arg name="keyboard_prefix" default="" doc="e.g. 'xterm -e' to read the keyboard in its own window"/>
  <arg name="record" default="false" doc="true: rosbag record the run's topics into the bag file (arg bag)"/>
  <arg name="bag" default="$(env PWD)/si_run.bag" doc="bag file for record:=true"/>
  <arg name="record_options" default="" doc="extra rosbag record options, e.g. --bz2"/>
  <include file="$(find sinav_core)/launch/sim_navigation.launch">
    <arg name="world" value="$(arg world)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="nav_profile" value="local"/>
    <arg name="global_costmap" value="false"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag" value="$(arg bag)"/>
    <arg name="record_options" value="$(arg record_options)"/>
  </include>
  <param if="$(arg moving_obstacles)" name="/move_base/moving_obstacles" value="true"/>
  <node pkg="sinav_core" type="si_node" name="shared_intelligence" output="screen">
    <param name="policy" value="$(arg rl)"/>
    <param if="$(arg moving_obstacles)" name="moving_horizon" value="2.0"/>
  </node>
  <node if="$(eval user == 'simulated')" pkg="sinav_core" type="simulated_user" name="simulated_user" output="screen">
    <param name="world" value="$(arg world)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="accuracy" value="$(arg accuracy)"/>
  </node>
  <node if="$(eval user == 'keyboard')" pkg="sinav_core" type="keyboard_user" name="keyboard_user" output="screen"
        launch-prefix="$(arg keyboard_prefix)"/>
</launch>
