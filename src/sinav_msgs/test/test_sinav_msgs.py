"""sinav_msgs: genpy (catkin) and rosbags agree on every message: definition hash and bytes."""

from __future__ import annotations

import pytest

from sinav_core.bags import sinav_typestore
from sinav_core.testing import filled_message, message_classes, rosbags_type, wire_bytes

SINAV_MESSAGES = message_classes("sinav_msgs")
EXPECTED = {"Decision", "Event", "FloatGrid", "ObstacleCluster", "ObstacleClusters", "PolicyGrids", "TrackedObstacle",
            "TrackedObstacles", "UserCommand"}




def test_every_designed_message_is_generated():
    assert {cls.__name__ for cls in SINAV_MESSAGES} == EXPECTED


def test_constants():
    from sinav_msgs.msg import Decision, Event, UserCommand

    assert (UserCommand.NONE, UserCommand.LEFT, UserCommand.RIGHT) == (0, 1, 2)
    assert [Event.SUBGOAL_REACHED, Event.GOAL_REACHED, Event.COLLISION, Event.TIMEOUT, Event.ABORTED,
            Event.RESET] == [1, 2, 3, 4, 5, 6]
    assert (Decision.SOURCE_RL, Decision.SOURCE_SI, Decision.SOURCE_USER) == ("rl", "si", "user")


@pytest.mark.parametrize("cls", SINAV_MESSAGES, ids=lambda cls: cls.__name__)
def test_md5_matches_rosbags(cls):
    _, md5 = sinav_typestore().generate_msgdef(rosbags_type(cls._type))
    assert md5 == cls._md5sum


@pytest.mark.parametrize("cls", SINAV_MESSAGES, ids=lambda cls: cls.__name__)
@pytest.mark.parametrize("seed", [0, 1])
def test_genpy_to_rosbags_and_back(cls, seed):
    store = sinav_typestore()
    original = filled_message(cls, seed)
    wire = wire_bytes(original)

    decoded = store.deserialize_ros1(wire, rosbags_type(cls._type))
    if hasattr(original, "header"):
        assert decoded.header.frame_id == original.header.frame_id
        assert decoded.header.stamp.sec == original.header.stamp.secs
    rewired = bytes(store.serialize_ros1(decoded, rosbags_type(cls._type)))
    assert rewired == wire

    back = cls()
    back.deserialize(rewired)
    assert back == original


def test_fields_survive_rosbags_by_name():
    from sinav_msgs.msg import ObstacleClusters

    original = filled_message(ObstacleClusters, 3)
    decoded = sinav_typestore().deserialize_ros1(wire_bytes(original), "sinav_msgs/msg/ObstacleClusters")
    assert decoded.algorithm == original.algorithm
    assert [c.size for c in decoded.clusters] == [c.size for c in original.clusters]
    assert decoded.clusters[0].closest_point.x == original.clusters[0].closest_point.x
    assert list(decoded.state) == pytest.approx(list(original.state))
