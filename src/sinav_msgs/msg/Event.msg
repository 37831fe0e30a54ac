# Something that happened in an episode or run.
Header header
uint8 SUBGOAL_REACHED=1
uint8 GOAL_REACHED=2
uint8 COLLISION=3
uint8 TIMEOUT=4
uint8 ABORTED=5
uint8 RESET=6
uint8 type
geometry_msgs/Pose pose    # where it happened (robot pose), in header.frame_id
string detail              # human-readable detail, e.g. what was hit
