"""The obstacle tracker node on a real roscore: in dynamic_1 (people walking around the robot) it
publishes confirmed moving tracks with velocities near the people's speeds, and RViz markers; the
messages convert to the moving obstacles move_base gives way to, and the pre-processing node puts
the nearest ones into the RL state of an agent with mover features (sinav_agent4_movers); a
person walking up behind a standing robot is tracked from the sonars alone."""

from __future__ import annotations

import math
import time

import pytest

from sinav_core.testing import RosLaunch
from sinav_core.tracking import TrackerParams

pytestmark = pytest.mark.ros


def _settled_moving(msg) -> int:
    """Moving tracks with 1.5 s of detections (a young track's velocity is still settling)."""
    return sum(o.moving and o.hits >= 15 for o in msg.obstacles)


def test_tracker_node_publishes_moving_tracks(rospy_node, roscore, tmp_path):
    from geometry_msgs.msg import PoseStamped
    from sinav_msgs.msg import ObstacleClusters, TrackedObstacles
    from visualization_msgs.msg import MarkerArray

    tracks, markers, states = [], [], []
    subs = [rospy_node.Subscriber("/sinav/tracks", TrackedObstacles, tracks.append),
            rospy_node.Subscriber("/sinav/tracks/markers", MarkerArray, markers.append),
            rospy_node.Subscriber("/sinav/clusters", ObstacleClusters, lambda m: states.append(list(m.state)))]
    goal = rospy_node.Publisher("/sinav/goal", PoseStamped, queue_size=1, latch=True)
    with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", tmp_path / "launch.log", world="dynamic_1",
                   rate=2, seed=0, global_costmap="false", agent="sinav_agent4_movers") as launch:
        launch.wait_for_topics("/sinav/tracks", timeout_s=60)
        message = PoseStamped()
        message.header.frame_id = "map"
        message.pose.position.x, message.pose.orientation.w = 1.0, 1.0
        goal.publish(message)
        deadline = time.monotonic() + 60
        while not (any(_settled_moving(m) >= 2 for m in tracks[-20:])
                   and any(s[18:22] != [2.0, 0.0, 0.0, 0.0] for s in states[-20:] if s)):
            assert time.monotonic() < deadline, launch.output()[-3000:]
            time.sleep(0.2)
    for sub in subs:
        sub.unregister()
    latest = next(m for m in reversed(tracks) if _settled_moving(m) >= 2)
    assert latest.header.frame_id == "odom"
    speeds = [math.hypot(o.velocity.x, o.velocity.y) for o in latest.obstacles if o.moving and o.hits >= 15]
    # the people and carts move at 0.2-0.4 m/s (a pingpong turn slows one down to static_speed)
    assert all(TrackerParams().static_speed < s < 0.8 for s in speeds), speeds
    assert len({o.id for o in latest.obstacles}) == len(latest.obstacles)
    assert markers and any(m.type == m.CYLINDER for array in markers for m in array.markers)
    assert all(o.unseen >= 0 and o.box_length >= 0 and o.box_width >= 0 for o in latest.obstacles)
    from sinav_core.ros.conversions import moving_obstacles_from_msg
    movers = moving_obstacles_from_msg(latest)
    with pytest.raises(ValueError, match="tracks in frame 'odom', not 'map'"):    # the nodes drop and count it
        moving_obstacles_from_msg(latest, "map")
    assert len(movers) == sum(o.moving for o in latest.obstacles)
    assert movers.time == pytest.approx(latest.header.stamp.to_sec())
    assert ((movers.radius > 0) | (movers.half_length >= 0.2)).all()     # a circle, or a box of 0.4 m at least
    # The agent's state: goal offset, 16 sectors, then the two nearest movers' (dx, dy, vx, vy).
    assert states and all(len(s) == 26 for s in states if s)
    movers_seen = [s[18:22] for s in states if s and s[18:22] != [2.0, 0.0, 0.0, 0.0]]
    assert movers_seen, "no mover in any state"
    assert all(math.hypot(dx, dy) <= 2.0 + 1e-6 and 0.0 < math.hypot(vx, vy) < 0.8 for dx, dy, vx, vy in movers_seen)


def test_tracker_node_tracks_a_person_walking_up_from_behind_by_the_sonars(rospy_node, roscore, tmp_path):
    """The person stays outside the laser's view: only the sonars' /sonar_base ranges show them."""
    from sinav_msgs.msg import TrackedObstacles

    from sinav_core.testing.worlds import from_behind

    tracks = []
    sub = rospy_node.Subscriber("/sinav/tracks", TrackedObstacles, tracks.append)
    with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", tmp_path / "launch.log",
                   world=str(from_behind(tmp_path)), rate=2, seed=0, global_costmap="false") as launch:
        launch.wait_for_topics("/sinav/tracks", timeout_s=60)
        deadline = time.monotonic() + 60

        def behind():
            # the robot stands at the odom frame's origin facing +x: behind it is x < 0
            return [o for m in tracks[-5:] for o in m.obstacles if o.moving and o.position.x < -0.5
                    and abs(o.position.y) < 0.4 and o.velocity.x > 0.1]
        while not behind():
            assert time.monotonic() < deadline, launch.output()[-3000:]
            time.sleep(0.2)
    sub.unregister()
    (person, *_) = behind()
    assert abs(person.velocity.x - 0.3) < 0.15 and person.unseen < 0.2, person
