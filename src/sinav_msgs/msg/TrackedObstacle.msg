# One tracked obstacle (sinav_core.tracking: constant-velocity Kalman filter), in the frame of the
# enclosing header.
uint32 id                        # stable over the track's life
geometry_msgs/Point position     # centre estimate [m]
geometry_msgs/Vector3 velocity   # [m/s]
float32[4] position_covariance   # 2 x 2, row-major [m^2]
float32[4] velocity_covariance   # 2 x 2, row-major [m^2/s^2]
float32 radius                   # estimated radius of the obstacle's footprint [m]
bool moving                      # the tracker's moving / static decision
uint32 hits                      # detections associated since the track's birth
float32 box_yaw                  # a box track: its orientation [rad] ...
float32 box_length               # ... and the largest extents it has shown along box_yaw ...
float32 box_width                # ... and across it [m]; both 0 for a round track
float32 unseen                   # [s] since its last detection (> 0: coasting or lost, where its prediction puts it)
