"""``record_run``: native ``rosbag record`` of the topics that make a sinav run
(sinav_core.bags.topics.RUN_TOPICS).

usage: rosrun sinav_core record_run BAG [ROSBAG_RECORD_OPTIONS ...]   (e.g. --bz2)

The process becomes ``rosbag record`` (exec), so roslaunch's Ctrl-C (SIGINT) reaches rosbag
directly and it closes the bag cleanly; rosbag writes chunk by chunk, so a crash loses at most the
last chunk."""

from __future__ import annotations

import os
import sys

__all__ = ["main", "record_command"]


def record_command(bag: str, options: list[str]) -> list[str]:
    from sinav_core.bags.topics import RUN_TOPICS

    return ["rosbag", "record", "-O", bag, *options, *RUN_TOPICS]


def main() -> None:
    import rospy

    args = rospy.myargv(sys.argv)[1:]   # without roslaunch's __name:= / __log:= arguments
    if not args or args[0].startswith("-"):
        sys.stderr.write("usage: record_run BAG [rosbag record options]\n")
        raise SystemExit(2)
    command = record_command(args[0], args[1:])
    print("record_run: " + " ".join(command), flush=True)
    os.execvp(command[0], command)
