# A rigid body: a wall, or a movable object. Several boxes make one composite body that moves
# as a whole (as the Lock task's obj1).
string id
geometry_msgs/Pose2D pose   # the body frame in the scene frame (yaw in radians)
Box[] boxes                 # at least one; poses in the body frame
