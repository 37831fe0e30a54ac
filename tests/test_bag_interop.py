"""Bags written by rosbags open in ROS's own rosbag, and the reverse (uncompressed and BZ2)."""

from __future__ import annotations


import genpy
import pytest
import rosbag
from nav_msgs.msg import Odometry
from rosbags.rosbag1 import Reader, Writer
from tf2_msgs.msg import TFMessage

from sinav_core.bags import sinav_typestore
from sinav_core.testing import filled_message, message_classes, rosbags_type, wire_bytes

GENPY_TYPES = [*message_classes("sinav_msgs"), Odometry, TFMessage]




def native_event(store, stamp_ns: int):
    """A sinav_msgs/Event built with rosbags' own classes (no genpy involved)."""
    types = store.types
    header = types["std_msgs/msg/Header"](
        seq=0, stamp=types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
        frame_id="map")
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=1.5, y=-2.0, z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    event_type = types["sinav_msgs/msg/Event"]
    return event_type(header=header, type=event_type.COLLISION, pose=pose, detail="wall_north")


@pytest.mark.parametrize("compression", [None, Writer.CompressionFormat.BZ2])
def test_rosbags_writes_rosbag_reads(tmp_path, compression):
    store = sinav_typestore()
    path = tmp_path / "written_by_rosbags.bag"
    expected = {}
    writer = Writer(path)
    if compression is not None:
        writer.set_compression(compression)  # must precede open()
    with writer:
        event_conn = writer.add_connection("/sinav/event", "sinav_msgs/msg/Event", typestore=store)
        for i in range(3):
            stamp = 10**9 * (i + 1)
            writer.write(event_conn, stamp, store.serialize_ros1(native_event(store, stamp), "sinav_msgs/msg/Event"))
        for cls in GENPY_TYPES:
            topic = f"/test/{cls.__name__.lower()}"
            message = filled_message(cls, 11)
            connection = writer.add_connection(topic, rosbags_type(cls._type), typestore=store)
            writer.write(connection, 5 * 10**9, wire_bytes(message))
            expected[topic] = message

    with rosbag.Bag(str(path)) as bag:
        info = bag.get_type_and_topic_info().topics
        assert info["/sinav/event"].msg_type == "sinav_msgs/Event"
        assert info["/sinav/event"].message_count == 3
        events = [(msg, t) for _, msg, t in bag.read_messages(topics=["/sinav/event"])]
        assert [t.to_nsec() for _, t in events] == [10**9, 2 * 10**9, 3 * 10**9]
        assert events[0][0].detail == "wall_north" and events[0][0].pose.position.x == 1.5
        for topic, message, _ in bag.read_messages(topics=list(expected)):
            assert message._md5sum == expected[topic]._md5sum
            assert wire_bytes(message) == wire_bytes(expected[topic])


@pytest.mark.parametrize("compression", [rosbag.Compression.NONE, rosbag.Compression.BZ2])
def test_rosbag_writes_rosbags_reads(tmp_path, compression):
    store = sinav_typestore()
    path = tmp_path / "written_by_rosbag.bag"
    sent = {f"/test/{cls.__name__.lower()}": filled_message(cls, 23) for cls in GENPY_TYPES}
    with rosbag.Bag(str(path), "w", compression=compression) as bag:
        for i, (topic, message) in enumerate(sent.items()):
            bag.write(topic, message, genpy.Time(100 + i))

    with Reader(path) as reader:
        seen = {}
        for connection, timestamp, raw in reader.messages():
            decoded = store.deserialize_ros1(raw, connection.msgtype)
            seen[connection.topic] = (connection, timestamp, bytes(store.serialize_ros1(decoded, connection.msgtype)))
    assert set(seen) == set(sent)
    for i, (topic, message) in enumerate(sent.items()):
        connection, timestamp, rewired = seen[topic]
        assert connection.msgtype == rosbags_type(message._type)
        assert timestamp == (100 + i) * 10**9
        assert rewired == wire_bytes(message)

