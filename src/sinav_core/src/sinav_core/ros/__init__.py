"""ROS adapters of sinav_core: thin nodes around the library classes (the only modules that import rospy)."""
