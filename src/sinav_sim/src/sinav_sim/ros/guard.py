"""What keeps a sinav node alive on bad input (docs/design.md, "Reliability").

One :class:`Guard` per node:

* :meth:`Guard.subscribe` checks each message (``sinav_sim.validation``: its header stamp against
  the node's clock, then its content) before the callback sees it; an invalid message is dropped with a throttled warning naming topic, field and value, and
  counted. A ValueError the callback itself raises is a drop too (the library's typed errors say
  what was wrong with the input).
* No exception ends a callback, a timer thread or an action callback: :meth:`Guard.call` logs it
  (throttled, with the node and the topic) and the node carries on.
* :meth:`Guard.loop` is a timer thread that survives ROS time jumping backwards (rospy.Timer's
  thread dies of ROSTimeMovedBackwardsException); :meth:`Guard.on_time_jump` handlers reset the
  node's state when it happens, as costmap_2d and move_base do.
* The drop counts and the node's own status (:meth:`Guard.set_status`) go out once a wall-clock
  second as diagnostic_msgs/DiagnosticArray on /diagnostics, also while a simulated clock stands
  still.

It is in sinav_sim, the lowest package, because the simulator node needs it too.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from sinav_sim.validation import STAMP_MAX_AGE, STAMP_MAX_AHEAD, InvalidMessage, check_stamp

__all__ = ["Guard"]

#: Seconds between two warnings of the same kind (topic and field, or place of an error).
WARN_PERIOD = 5.0
#: How often (wall clock) ROS time is watched for backward jumps and diagnostics are published.
WATCH_PERIOD = 0.1
DIAGNOSTICS_PERIOD = 1.0


class Guard:
    """Validation, exception fencing, time-jump handling and diagnostics of one node."""

    def __init__(self, node: str) -> None:
        self.node = node
        self.dropped: Counter[str] = Counter()    # "topic field" -> messages dropped
        self.errors: Counter[str] = Counter()     # "place ExceptionType" -> exceptions caught
        self.level, self.message = DiagnosticStatus.OK, "ok"
        self._lock = threading.Lock()
        self._last_warning: dict[str, float] = {}
        self._jump_handlers: list[Callable[[rospy.Time, rospy.Time], None]] = []
        self._last_now: rospy.Time | None = None
        self._diagnostics = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=2)
        threading.Thread(target=self._watch, name=f"{node} guard", daemon=True).start()

    # --- messages --------------------------------------------------------------------------------------

    def subscribe(self, topic: str, msg_type: type, callback: Callable[[Any], None],
                  check: Callable[[Any], None] | None = None, queue_size: int = 1,
                  max_age: float = STAMP_MAX_AGE, max_ahead: float = STAMP_MAX_AHEAD) -> rospy.Subscriber:
        """rospy.Subscriber whose callback only sees messages stamped within ``max_age`` behind and
        ``max_ahead`` ahead of the node's clock (if they have a header) that pass ``check``; nothing
        it raises ends the subscription."""
        def guarded(msg: Any) -> None:
            self.call(topic, _checked, msg)

        def _checked(msg: Any) -> None:
            header = getattr(msg, "header", None)
            if header is not None:
                check_stamp(header.stamp.to_nsec(), rospy.Time.now().to_nsec(), max_age, max_ahead)
            if check is not None:
                check(msg)
            callback(msg)

        return rospy.Subscriber(topic, msg_type, guarded, queue_size=queue_size)

    def drop(self, topic: str, error: ValueError) -> None:
        """Count and (throttled) log a message of ``topic`` that cannot be used."""
        field = error.field if isinstance(error, InvalidMessage) else "content"
        key = f"{topic} {field}"
        with self._lock:
            self.dropped[key] += 1
            count = self.dropped[key]
        self._warn(key, f"{self.node}: dropped {topic}: {error} ({count} dropped so far)")

    def call(self, place: str, function: Callable[..., Any], *args: Any) -> Any:
        """``function(*args)``; a ValueError is a dropped input of ``place``, any other exception is
        logged with the node and the place (after the node's shutdown began, only at debug level).
        Never raises (returns None then)."""
        try:
            return function(*args)
        except ValueError as exc:
            self.drop(place, exc)
        except Exception as exc:   # noqa: BLE001 - the point: no exception may end a callback thread
            if rospy.is_shutdown() or rospy.core.is_shutdown_requested() or \
                    isinstance(exc, rospy.ROSException) and "closed" in str(exc):
                # Ctrl-C closes the topics under a running callback ("topic was closed during
                # publish()", "publish() to a closed topic"), at times before rospy's shutdown
                # flag is up: the end of the node, not an error in it.
                rospy.logdebug(f"{self.node}: {place} stopped by the shutdown: {exc!r}")
                return None
            key = f"{place} {type(exc).__name__}"
            with self._lock:
                self.errors[key] += 1
            self._warn(key, f"{self.node}: error in {place} (the node goes on): {exc!r}\n{traceback.format_exc()}",
                       error=True)
        return None

    def _warn(self, key: str, text: str, error: bool = False) -> None:
        now = time.monotonic()
        with self._lock:
            if now - self._last_warning.get(key, -WARN_PERIOD) < WARN_PERIOD:
                return
            self._last_warning[key] = now
        (rospy.logerr if error else rospy.logwarn)(text)

    # --- time ------------------------------------------------------------------------------------------

    def on_time_jump(self, handler: Callable[[rospy.Time, rospy.Time], None]) -> None:
        """Call ``handler(before, after)`` when ROS time moves backwards (a second ``rosbag play``,
        a simulator's /clock restarting)."""
        self._jump_handlers.append(handler)

    def check_time(self) -> rospy.Time:
        """ROS time now, after running the jump handlers if it went back since the last look."""
        with self._lock:     # read under the lock: two threads' looks must not cross
            now = rospy.Time.now()
            before, self._last_now = self._last_now, now
        if before is not None and now < before:
            rospy.logwarn(f"{self.node}: ROS time moved backwards from {before.to_sec():.3f} to "
                          f"{now.to_sec():.3f} s: resetting")
            for handler in self._jump_handlers:
                self.call("time jump", handler, before, now)
        return now

    def loop(self, rate_hz: float, function: Callable[[rospy.Time], None], name: str) -> threading.Thread:
        """Run ``function(now)`` at ``rate_hz`` of ROS time in a thread until shutdown; a backward
        jump restarts the rate instead of ending the thread, and runs the jump handlers first."""
        def run() -> None:
            rate = rospy.Rate(rate_hz, reset=True)
            while not rospy.is_shutdown():
                try:
                    rate.sleep()
                except rospy.ROSInterruptException:
                    return
                self.call(name, function, self.check_time())

        thread = threading.Thread(target=run, name=f"{self.node} {name}", daemon=True)
        thread.start()
        return thread

    # --- diagnostics -----------------------------------------------------------------------------------

    def set_status(self, level: int, message: str) -> None:
        """The node's own state for /diagnostics (DiagnosticStatus.OK / WARN / ERROR and why)."""
        with self._lock:
            self.level, self.message = level, message

    def diagnostics(self) -> DiagnosticArray:
        """The node's status: its own state, the drop count per topic and field, the errors caught."""
        with self._lock:
            dropped, errors, level, message = dict(self.dropped), dict(self.errors), self.level, self.message
        if level == DiagnosticStatus.OK and (dropped or errors):
            message = f"ok; dropped {sum(dropped.values())} invalid messages, caught {sum(errors.values())} errors"
        values = [KeyValue(key=f"dropped {key}", value=str(count)) for key, count in sorted(dropped.items())]
        values += [KeyValue(key=f"error {key}", value=str(count)) for key, count in sorted(errors.items())]
        status = DiagnosticStatus(level=level, name=self.node, message=message, hardware_id=self.node, values=values)
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        return array

    def _watch(self) -> None:
        published = time.monotonic()
        while not rospy.is_shutdown():
            time.sleep(WATCH_PERIOD)
            self.call("time watch", self.check_time)
            if time.monotonic() - published >= DIAGNOSTICS_PERIOD:
                published = time.monotonic()
                self.call("/diagnostics", self._publish_diagnostics)

    def _publish_diagnostics(self) -> None:
        try:
            self._diagnostics.publish(self.diagnostics())
        except rospy.ROSException:
            if not rospy.is_shutdown():    # the topic closes as the node shuts down: nothing to say then
                raise
