# One obstacle cluster of the local costmap (docs/design.md), in the frame of the enclosing header.
geometry_msgs/Point closest_point  # cluster point closest to the robot (or alpha-shape boundary point)
geometry_msgs/Point centroid       # mean of the cluster's cells
uint32 size                        # number of occupied cells in the cluster
float32 distance                   # distance robot -> closest_point [m], clipped to l_max
