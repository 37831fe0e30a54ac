"""A client started before the simulator's first /clock: with /use_sim_time set, ROS time is 0
until then, so a wait with a ROS-time timeout returns at once; send_goal waits for valid time
first and gets its goal SUCCEEDED once the graph comes up."""

from __future__ import annotations

import subprocess
import time

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


def test_send_goal_started_before_the_clock_succeeds(rospy_node, roscore, tmp_path):
    rospy = rospy_node
    rospy.set_param("/use_sim_time", True)
    client = subprocess.Popen(["rosrun", "sinav_core", "send_goal", "1.0", "-0.4", "0.0", "--timeout", "60"],
                              env=roscore.client_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(3.0)                       # the client is up and sees time 0
        assert client.poll() is None, client.communicate()[0]
        with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", tmp_path / "launch.log", world="static_1",
                       rate=2) as launch:
            output, _ = client.communicate(timeout=180)
            assert client.returncode == 0, output + launch.output()[-2000:]
        assert "SUCCEEDED" in output and "goal reached" in output
    finally:
        client.kill()
