"""ROS adapters of sinav_sim (the only modules here that import rospy)."""
