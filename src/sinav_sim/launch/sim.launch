<launch>
  <!-- The sinav ODE simulator: publishes /clock (use_sim_time), /scan, /sonar_base,
       /mobile_base_controller/odom, /tf (map -> odom -> base_footprint), /tf_static (base_link, sensors),
       /sinav/ground_truth, /sinav/event; takes
       /mobile_base_controller/cmd_vel. Services: /sinav_sim/reset, /sinav_sim/teleport. -->
  <arg name="world" default="office" doc="shipped world name or path to a world YAML file"/>
  <arg name="rate" default="1.0" doc="real-time factor: 1 real time, 5 five times faster, 0 as fast as possible"/>
  <arg name="seed" default="0" doc="seed of every random source"/>
  <arg name="collision_ends_run" default="false" doc="halt the robot at its first collision until reset"/>
  <arg name="laser_noise" default="0.01" doc="laser range noise std [m]"/>
  <arg name="odom_yaw_drift" default="0.0" doc="odometry yaw drift [rad/s]"/>
  <arg name="localization" default="fake_localization"
       doc="map -> odom: fake_localization (ground truth), odometry (where odometry started) or none (another node localises)"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="sinav_sim" type="sim_node" name="sinav_sim" output="screen" required="true">
    <param name="world" value="$(arg world)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="collision_ends_run" value="$(arg collision_ends_run)"/>
    <param name="laser_noise" value="$(arg laser_noise)"/>
    <param name="odom_yaw_drift" value="$(arg odom_yaw_drift)"/>
    <param name="localization" value="$(arg localization)"/>
  </node>
</launch>
