# The confirmed tracks of the obstacle tracker at one scan.
Header header
TrackedObstacle[] obstacles
