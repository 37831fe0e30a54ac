"""The shared-intelligence graph on a real roscore: simulator + costmap + move_base + pre-processing
+ the SI node with the shipped RL policy + the simulated user, recorded with native rosbag. The SI
node publishes every policy grid and its decisions, sends subgoals through move_base, and the robot
reaches the first target; the recorded bag renders one decision with `sinav si render`."""

from __future__ import annotations

import math
import subprocess
import time

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def si_graph(roscore, tmp_path_factory):
    folder = tmp_path_factory.mktemp("si_launch")
    with RosLaunch(roscore, "sinav_core", "si_experiment.launch", folder / "roslaunch.log", user="simulated",
                   rate=3, seed=0, record="true", bag=folder / "si_run.bag") as launch:
        launch.wait_for_topics("/sinav/policy_grids", "/sinav/decision", "/sinav/user_command", timeout_s=90)
        launch.bag = folder / "si_run.bag"
        yield launch


def test_si_node_publishes_grids_decides_and_drives_to_the_first_target(rospy_node, si_graph):
    rospy = rospy_node
    from nav_msgs.msg import Odometry
    from sinav_msgs.msg import Decision, Event, PolicyGrids, UserCommand

    grids, decisions, commands, events, truth = [], [], [], [], []
    subs = [rospy.Subscriber("/sinav/policy_grids", PolicyGrids, grids.append),
            rospy.Subscriber("/sinav/decision", Decision, decisions.append),
            rospy.Subscriber("/sinav/user_command", UserCommand, commands.append),
            rospy.Subscriber("/sinav/event", Event, events.append),
            rospy.Subscriber("/sinav/ground_truth", Odometry, truth.append)]
    deadline = time.monotonic() + 120
    while not any(e.type == Event.GOAL_REACHED for e in events):
        assert time.monotonic() < deadline, (f"first target not reached: {len(decisions)} decisions, "
                                             f"{len(commands)} commands\n{si_graph.output()[-3000:]}")
        time.sleep(0.2)
    for sub in subs:
        sub.unregister()
    last = grids[-1]
    assert last.names == ["obstacle", "distance", "direction", "user", "rl", "fused"]
    cells = last.info.width * last.info.height
    assert cells == 160 * 160 and all(len(g.data) == cells for g in last.grids)
    assert all(0.0 <= min(g.data) and max(g.data) <= 1.0 for g in last.grids)
    assert sum(last.grids[-1].data) == pytest.approx(1.0, rel=1e-3)
    decision = decisions[-1]
    assert decision.source == Decision.SOURCE_SI and decision.header.frame_id == "odom"
    assert {"obstacle", "distance", "direction", "rl"} <= set(decision.policies)
    assert len(decision.state) == 18 and len(decision.action) == 2 and decision.fused_max > 0
    assert commands, "the simulated user never commanded"
    first, final = truth[0].pose.pose.position, truth[-1].pose.pose.position
    assert math.hypot(final.x - first.x, final.y - first.y) > 1.0


def test_the_recorded_run_renders_a_decision(si_graph, tmp_path):
    from sinav_core.cli import main
    from sinav_core.si.recorded import read_decision

    si_graph.stop()   # SIGINT: rosbag record closes the bag
    assert si_graph.bag.is_file(), si_graph.output()[-2000:]
    recorded = read_decision(si_graph.bag, at=5.0)
    assert set(recorded.grids) == {"obstacle", "distance", "direction", "user", "rl", "fused"}
    assert recorded.subgoal is not None and recorded.occupancy is not None
    assert main(["si", "render", str(si_graph.bag), "--time", "5", "--out", str(tmp_path / "d.png")]) == 0
    assert (tmp_path / "d.png").read_bytes().startswith(b"\x89PNG")


def test_si_node_refuses_an_unusable_policy_file(roscore, tmp_path):
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a policy")
    result = subprocess.run(["rosrun", "sinav_core", "si_node", f"_policy:={broken}", "__name:=si_broken"],
                            env=roscore.client_env(), capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert str(broken) in result.stdout + result.stderr and "Traceback" not in result.stderr


def test_si_node_drops_bad_input_and_keeps_deciding(rospy_node, roscore, tmp_path):
    """Alone on the roscore (no simulator, wall time): a costmap whose data does not match its size,
    a stale costmap (stamped 10 s ago, ~costmap_timeout 1 s) and an unknown command value are logged
    and dropped; a fresh valid costmap then gives decisions."""
    rospy = rospy_node
    from nav_msgs.msg import OccupancyGrid, Odometry
    from sinav_msgs.msg import Decision, UserCommand

    log = open(tmp_path / "si_node.log", "wb")
    node = subprocess.Popen(["rosrun", "sinav_core", "si_node", "_policy:=none", "__name:=si_alone"],
                            env=roscore.client_env(), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        decisions = []
        sub = rospy.Subscriber("/sinav/decision", Decision, decisions.append)
        costmap_pub = rospy.Publisher("/move_base/local_costmap/costmap", OccupancyGrid, queue_size=1)
        odom_pub = rospy.Publisher("/mobile_base_controller/odom", Odometry, queue_size=1)
        command_pub = rospy.Publisher("/sinav/user_command", UserCommand, queue_size=1)
        deadline = time.monotonic() + 30
        while costmap_pub.get_num_connections() == 0 or command_pub.get_num_connections() == 0:
            assert time.monotonic() < deadline and node.poll() is None, (tmp_path / "si_node.log").read_text()
            time.sleep(0.1)
        odom = Odometry()
        odom.pose.pose.orientation.w = 1.0
        grid = OccupancyGrid()
        grid.header.stamp = rospy.Time.from_sec(time.time())     # the node runs on wall time
        grid.header.frame_id = "odom"
        grid.info.width = grid.info.height = 80
        grid.info.resolution = 0.05
        grid.info.origin.position.x = grid.info.origin.position.y = -2.0
        grid.data = [0] * 100                                  # does not match 80 x 80
        for _ in range(3):
            odom_pub.publish(odom)
            costmap_pub.publish(grid)
            command_pub.publish(UserCommand(command=7))
            time.sleep(0.3)
        grid.data = [0] * (80 * 80)
        grid.header.stamp = rospy.Time.from_sec(time.time() - 10.0)
        for _ in range(3):
            odom_pub.publish(odom)
            costmap_pub.publish(grid)
            time.sleep(0.3)
        assert node.poll() is None and not decisions
        deadline = time.monotonic() + 20
        while not decisions:
            grid.header.stamp = rospy.Time.from_sec(time.time())
            odom_pub.publish(odom)
            costmap_pub.publish(grid)
            assert time.monotonic() < deadline, (tmp_path / "si_node.log").read_text()
            time.sleep(0.2)
        sub.unregister()
        assert decisions[-1].subgoal.position.x == pytest.approx(0.8, abs=0.06)   # straight ahead at d_min
        output = (tmp_path / "si_node.log").read_text()
        assert "dropped /move_base/local_costmap/costmap: len(data) = 100" in output
        assert "dropped /sinav/user_command" in output and "unknown user command 7" in output and "s old" in output
    finally:
        from sinav_core.testing.roscore import stop_process_group

        stop_process_group(node, timeout_s=10)
        log.close()


def test_moving_obstacles_launch_argument_wires_the_tracks_into_si_and_move_base(rospy_node, roscore, tmp_path):
    """si_experiment.launch moving_obstacles:=true: the SI node predicts with moving_horizon 2 s and
    move_base gives way, both subscribed to the tracker's /sinav/tracks, and decisions still flow."""
    import rosgraph
    from sinav_msgs.msg import Decision

    with RosLaunch(roscore, "sinav_core", "si_experiment.launch", tmp_path / "roslaunch.log", user="simulated",
                   rl="none", rate=2, seed=0, moving_obstacles="true") as launch:
        launch.wait_for_topics("/sinav/decision", "/sinav/tracks", timeout_s=90)
        assert rospy_node.wait_for_message("/sinav/decision", Decision, timeout=30).source == Decision.SOURCE_SI
        assert rospy_node.get_param("/shared_intelligence/moving_horizon") == pytest.approx(2.0)
        assert rospy_node.get_param("/move_base/moving_obstacles") is True
        # each node subscribes once it is up; under load move_base can come up after the first decisions
        deadline = time.monotonic() + 30
        while True:
            _, subscribers, _ = rosgraph.Master("/test_si_moving").getSystemState()
            readers = dict(subscribers).get("/sinav/tracks", [])
            if {"/shared_intelligence", "/move_base"} <= set(readers):
                break
            assert time.monotonic() < deadline, (readers, launch.output()[-2000:])
            time.sleep(0.5)
