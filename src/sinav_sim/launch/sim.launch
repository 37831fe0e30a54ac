<launch>
  <!-- The sinav ODE simulator: publishes /clock (use_sim_time), /scan, /sonar_base,
       /mobile_base_controller/odom, /tf (map -> odom -> base_footprint), /tf_static (base_link, sensors),
       /sinav/ground_truth, /sinav/event; takes
       /mobile_base_controller/cmd_vel. Services: /sinav_sim/reset, /sinav_sim/teleport. -->
  <arg name="world" default="office" doc="shipped world name or path to a world YAML file"/>
  <arg name="rate" default="1.0" doc="real-time factor: 1 real time, 5 five times faster, 0 as fast as possible"/>
  <arg name="seed" default="0" doc="seed of every random source"/>
  <arg name="collision_ends_run" default="" doc="true: halt the robot at its first collision until reset"/>
  <arg name="laser_noise" default="" doc="laser range noise std [m] (default: sinav_sim.robot.LaserParams)"/>
  <arg name="odom_yaw_drift" default="" doc="odometry yaw drift [rad/s] (default: sinav_sim.robot.OdometryNoise)"/>
  <arg name="localization" default=""
       doc="map -> odom: fake_localization (ground truth, the default), odometry (where odometry started) or none (another node localises)"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="sinav_sim" type="sim_node" name="sinav_sim" output="screen" required="true" clear_params="true">
    <param name="world" value="$(arg world)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="seed" value="$(arg seed)"/>
    <param if="$(eval arg('collision_ends_run') != '')" name="collision_ends_run" value="$(arg collision_ends_run)"/>
    <param if="$(eval arg('laser_noise') != '')" name="laser_noise" value="$(arg laser_noise)"/>
    <param if="$(eval arg('odom_yaw_drift') != '')" name="odom_yaw_drift" value="$(arg odom_yaw_drift)"/>
    <param if="$(eval arg('localization') != '')" name="localization" value="$(arg localization)"/>
  </node>
</launch>
