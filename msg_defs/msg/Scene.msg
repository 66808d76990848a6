# A planar pick-and-place scene: what the planner plans on.
std_msgs/Header header
string name                   # e.g. the built-in scene it came from
Bounds bounds
Agent agent
Body[] walls                  # fixed
Body[] objects                # movable, the goal object included
string goal_object_id         # the object to deliver
Box goal                      # region the goal object's centre must reach
string[] relocatable_ids      # objects the planner may move out of the way
