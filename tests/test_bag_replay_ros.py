"""ROS-mode replay: the fast-mode reference bag's inputs played with `rosbag play --clock` into the
real costmap, pre-processing and shared-intelligence nodes (replay.launch) on a private roscore,
their outputs recorded by native rosbag. Each node computes exactly what the library computes from
the inputs it had (stage-wise replay of the ROS recording), and the ROS graph's costmap and
decisions match fast mode's from the same inputs within the tolerance docs/bags.md states."""

from __future__ import annotations

import subprocess
import time
import xmlrpc.client

import pytest

from sinav_core.bags.references import REFERENCE_DIR
from sinav_core.bags.replay import CLUSTERS, COSTMAP, DECISION, GRIDS, PLAYED_TOPICS, compare_bags, replay_bag
from sinav_core.ddpg.policy import SHIPPED_POLICY
from sinav_core.testing import RosLaunch

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: node -> topics it must have subscribed before the bag is played
_SUBSCRIPTIONS = {"/local_costmap": ("/scan", "/sonar_base", "/tf_static"),
                  "/preprocessing": ("/move_base/local_costmap/costmap",),
                  "/shared_intelligence": ("/sinav/user_command", "/move_base/local_costmap/costmap")}


def _wait_for_subscriptions(core, timeout_s: float = 60.0) -> None:
    master = xmlrpc.client.ServerProxy(core.uri)
    deadline = time.monotonic() + timeout_s
    while True:
        _, _, (_, subscribers, _) = master.getSystemState("/sinav_test")
        nodes = {topic: set(names) for topic, names in subscribers}
        missing = [(node, topic) for node, topics in _SUBSCRIPTIONS.items() for topic in topics
                   if node not in nodes.get(topic, ())]
        if not missing and any(n.startswith("/record") for n in nodes.get("/sinav/decision", ())):
            return
        assert time.monotonic() < deadline, f"nodes never subscribed: {missing}"
        time.sleep(0.2)


@pytest.fixture(scope="module")
def ros_recording(roscore, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ros_replay")
    out = folder / "ros.bag"
    with RosLaunch(roscore, "sinav_core", "replay.launch", folder / "roslaunch.log", bag="unused", out=out,
                   play="false") as launch:
        _wait_for_subscriptions(roscore)
        # --delay: the nodes connect to rosbag play's new publishers before it starts publishing.
        played = subprocess.run(["rosbag", "play", "--clock", "--quiet", "--delay", "2",
                                 str(REFERENCE_DIR / "si_fast.bag"), "--topics", *PLAYED_TOPICS],
                                env=roscore.client_env(), capture_output=True, text=True, timeout=120)
        assert played.returncode == 0, played.stderr
        time.sleep(1.0)                                  # the last decisions reach rosbag record
        log = launch
    assert out.is_file(), log.output()[-3000:]
    return out


def test_each_ros_node_computes_what_the_library_computes_from_its_inputs(ros_recording):
    report = replay_bag(ros_recording, policy=str(SHIPPED_POLICY))
    topics = {t.topic: t for t in report.topics}
    for topic in (CLUSTERS, GRIDS, DECISION):
        # Exact but for the rare message whose input the bag cannot pin down (a node that lagged at
        # start-up took an older odometry than the replay can know).
        t = topics[topic]
        assert t.compared >= 0.9 * t.recorded > 50, (topic, report.to_markdown())
        assert t.percentile(95) == 0.0 and t.beyond_tolerance <= 0.03 * t.compared, (topic, report.to_markdown())
    # The costmap node's timer takes the scans it has received: within the ROS tolerance, but for the
    # rare map of a timer that lagged by more scans than the replay tries (10.7 % of cells in one map
    # of a CI run on a loaded machine).
    costmap = topics[COSTMAP]
    assert costmap.compared > 50 and costmap.percentile(95) <= 0.05, report.to_markdown()
    assert costmap.beyond_tolerance <= 0.03 * costmap.compared, report.to_markdown()


def test_ros_graph_and_fast_mode_agree_on_the_same_inputs(ros_recording):
    report = compare_bags(REFERENCE_DIR / "si_fast.bag", ros_recording)
    topics = {t.topic: t for t in report.topics}
    costmap, decision = topics[COSTMAP], topics[DECISION]
    assert costmap.compared > 50 and decision.compared > 50, report.to_markdown()
    # The equivalence claim of docs/bags.md: the same costmap up to a few cells, and subgoals within
    # a few cells' width (the ROS timers decide a tick or two away from fast mode's).
    assert costmap.percentile(50) <= 0.03 and costmap.percentile(95) <= 0.08, report.to_markdown()
    assert decision.percentile(50) <= 0.1, report.to_markdown()
