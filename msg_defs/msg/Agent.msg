# The disc-shaped agent (a 2-DoF planar robot).
geometry_msgs/Pose2D pose
float64 radius   # m
