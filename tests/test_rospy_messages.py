"""Every sinav_msgs message goes through a real roscore with rospy, and `rostopic echo` shows one."""

from __future__ import annotations

import subprocess
import threading
import time

import pytest

from sinav_core.testing import filled_message, message_classes

pytestmark = pytest.mark.ros


def wait_for(predicate, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


@pytest.mark.parametrize("cls", message_classes("sinav_msgs"), ids=lambda cls: cls.__name__)
def test_publish_and_receive(rospy_node, cls):
    rospy = rospy_node
    topic = f"/sinav_test/{cls.__name__.lower()}"
    sent = filled_message(cls, 7)
    received: list = []
    done = threading.Event()

    def on_message(message):
        received.append(message)
        done.set()

    subscriber = rospy.Subscriber(topic, cls, on_message)
    publisher = rospy.Publisher(topic, cls, queue_size=1, latch=True)
    try:
        publisher.publish(sent)
        assert done.wait(10.0), f"nothing received on {topic}"
        assert received[0] == sent
    finally:
        subscriber.unregister()
        publisher.unregister()


def test_rostopic_echo_shows_a_sinav_message(rospy_node, roscore):
    from sinav_msgs.msg import Event

    event = Event(type=Event.COLLISION, detail="hit desk_3")
    event.header.frame_id = "map"
    publisher = rospy_node.Publisher("/sinav_test/echo_event", Event, queue_size=1, latch=True)
    publisher.publish(event)
    try:
        result = subprocess.run(["rostopic", "echo", "-n", "1", "/sinav_test/echo_event"],
                                env=roscore.client_env(), capture_output=True, text=True, timeout=30)
    finally:
        publisher.unregister()
    assert result.returncode == 0, result.stderr
    assert "type: 3" in result.stdout
    assert 'detail: "hit desk_3"' in result.stdout


@pytest.mark.parametrize("cls", message_classes("sinav_msgs"), ids=lambda cls: cls.__name__)
def test_rosmsg_show(roscore, cls):
    result = subprocess.run(["rosmsg", "show", cls._type], env=roscore.client_env(),
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr
    for slot in cls.__slots__:
        assert slot in result.stdout
