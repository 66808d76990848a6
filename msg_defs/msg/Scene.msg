# A planar pick-and-place scene: what the planner plans on.
std_msgs/Header header
string name                   # e.g. the built-in scene it came from
Bounds bounds
Agent agent
Body[] walls                  # fixed
Body[] objects                # movable, the goal object included
string goal_object_id         # the object to deliver
Box goal                      # region the goal object's centre must reach
float64 goal_yaw              # rad: the heading the goal object must end with (when goal_yaw_tolerance >= 0)
float64 goal_yaw_tolerance -1.0   # rad, 0..pi: how far its final heading may differ; negative: any heading
string[] relocatable_ids      # objects the planner may move out of the way
