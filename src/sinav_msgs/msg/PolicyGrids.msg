# The shared-intelligence policy grids of one decision (docs/design.md), for inspection and bags.
Header header
nav_msgs/MapMetaData info  # geometry shared by every grid (same as the local costmap)
string[] names             # one name per grid, e.g. obstacle, distance, direction, user, rl, fused
FloatGrid[] grids          # grids[i] belongs to names[i]; values in [0, 1]
