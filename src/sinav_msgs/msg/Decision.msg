# One decision of the RL agent or of the shared-intelligence fusion.
Header header
# Sources: rl = the DDPG actor alone, si = the shared-intelligence fusion (with or without the RL
# grid), user = the user's command alone. (String constants take the rest of the line verbatim.)
string SOURCE_RL=rl
string SOURCE_SI=si
string SOURCE_USER=user
string source
uint32 episode
uint32 step
float32[] state            # the state the decision was made from
float32[] action           # (dx, dy) subgoal offset [m], world-aligned, relative to the robot
geometry_msgs/Pose subgoal # subgoal pose in header.frame_id
# Shared intelligence (source si): the policies that shaped the decision (obstacle, distance,
# direction, user, rl), the normalised fused grid's maximum, and the user's intent point u_i
# (the RL goal is u_i, or with rl_intent_memory the last command's direction), in header.frame_id.
string[] policies
float32 fused_max
geometry_msgs/Point intent
