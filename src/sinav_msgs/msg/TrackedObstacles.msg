# The known tracks of the obstacle tracker at one scan: the confirmed ones and the lost ones still
# kept (TrackedObstacle.unseen > 0), where their predictions put them.
Header header
TrackedObstacle[] obstacles
