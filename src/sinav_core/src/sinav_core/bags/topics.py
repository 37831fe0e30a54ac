"""The topics that make a sinav run, defined once: what `rosbag record` takes in ROS mode
(``record:=true`` on the launch files, through the ``record_run`` node)."""

from __future__ import annotations

__all__ = ["INPUT_TOPICS", "OUTPUT_TOPICS", "RUN_CONFIG_TOPIC", "RUN_TOPICS"]

#: What the stack consumes: time, sensors, odometry, frames, goals and the user's commands.
INPUT_TOPICS = (
    "/clock", "/scan", "/sonar_base", "/mobile_base_controller/odom", "/tf", "/tf_static",
    "/sinav/goal", "/move_base_simple/goal", "/sinav/user_command",
)

#: What it computes and decides, and the simulator's ground truth and events to score it.
OUTPUT_TOPICS = (
    "/move_base/local_costmap/costmap", "/sinav/clusters", "/sinav/decision", "/sinav/policy_grids",
    "/move_base/goal", "/move_base/status", "/move_base/result", "/move_base/feedback", "/move_base/plan",
    "/mobile_base_controller/cmd_vel", "/sinav/event", "/sinav/ground_truth", "/sinav/tracks",
)

#: The parameters of the run that made the bag (std_msgs/String, YAML; fast mode writes it), for its replay.
RUN_CONFIG_TOPIC = "/sinav/run_config"

RUN_TOPICS = INPUT_TOPICS + OUTPUT_TOPICS + (RUN_CONFIG_TOPIC,)
