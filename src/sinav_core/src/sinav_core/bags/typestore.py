"""A rosbags typestore that knows every message type sinav records.

rosbags' ROS1_NOETIC store lacks ``tf2_msgs``, ``move_base_msgs`` and of course ``sinav_msgs``
(docs/design.md, "Workspace and runtime"); they are registered here from the same .msg files
catkin generates genpy code from, so definitions and md5 sums agree with what rospy publishes.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from sinav_core.paths import msg_dir

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ["EXTRA_PACKAGES", "sinav_typestore"]

#: Message packages registered on top of ROS1_NOETIC, in dependency order.
EXTRA_PACKAGES = ("tf2_msgs", "move_base_msgs", "sinav_msgs")


@lru_cache(maxsize=1)
def sinav_typestore() -> Typestore:
    """ROS1 Noetic typestore plus tf2_msgs, move_base_msgs and sinav_msgs (built once, cached)."""
    typestore = get_typestore(Stores.ROS1_NOETIC)
    for package in EXTRA_PACKAGES:
        types = {}
        for path in sorted(msg_dir(package).glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
        typestore.register(types)
    return typestore
