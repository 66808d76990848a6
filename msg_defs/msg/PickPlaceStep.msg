# One grasp-and-release cycle of the plan.
string object_id
bool obstacle_relocation          # true: an obstacle moved out of the way; false: the goal object
geometry_msgs/Pose2D pick_pose    # object pose when grasped
geometry_msgs/Pose2D place_pose   # object pose when released
uint32 first_point                # index range of this step in the trajectory (pick approach
uint32 last_point                 # through release), inclusive
uint32 grasp_point                # first point at which the object is held (it moves with the
                                  # agent from here through last_point)
