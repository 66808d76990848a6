# A rectangle of a body, or the goal region.
# In Body.boxes the pose is relative to the body's frame; as a goal region it is absolute.
geometry_msgs/Pose2D pose
float64 size_x   # full side length along the box's own x axis, m
float64 size_y   # full side length along the box's own y axis, m
