"""sinav_core: the algorithms of the sinav shared-intelligence navigation stack.

Every module here is plain, typed Python that never imports rospy, so it runs and tests without a
roscore. ROS nodes (``sinav_core.ros``) are thin adapters around these modules.
"""

__version__ = "0.1.0"
