# Output of the pre-processing: clusters of the thresholded costmap and the RL state built from them.
Header header
string algorithm          # birch | dbscan | meanshift
string boundary           # closest_point | alpha_shape
float32 threshold         # occupancy probability threshold (value/100 >= threshold is occupied)
geometry_msgs/Point robot # robot position the distances and offsets are relative to
ObstacleCluster[] clusters  # nearest first
float32[] state           # 8 or 14 element RL state (goal offset first), empty without a goal
