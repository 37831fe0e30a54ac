"""Waiting for ROS time to be valid. Under ``/use_sim_time`` (the simulator, ``rosbag play
--clock``, Gazebo) ``rospy.Time.now()`` is 0 until the first /clock message, and every wait with a
ROS-time timeout made before then returns at once — ``SimpleActionClient.wait_for_server(timeout)``
included, which is why a client started together with the graph often reports "no move_base
action server". Every sinav client waits for valid time first; external clients should too."""

from __future__ import annotations

import time

import rospy

__all__ = ["wait_for_valid_time"]


def wait_for_valid_time(timeout: float = 30.0) -> None:
    """Return once ROS time is not zero; TimeoutError after ``timeout`` wall seconds."""
    deadline = time.monotonic() + timeout
    while rospy.Time.now().is_zero():
        if rospy.is_shutdown():
            raise rospy.ROSInterruptException("shutdown while waiting for /clock")
        if time.monotonic() > deadline:
            raise TimeoutError(f"no /clock within {timeout:.0f} s (/use_sim_time is set): is the simulator or "
                               f"`rosbag play --clock` running?")
        time.sleep(0.05)
