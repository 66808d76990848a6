uint32 optimizer_calls
uint32 optimizer_iterations
uint32 rrt_calls
uint32 search_nodes_expanded
uint32 pick_and_place_count            # real grasp-and-release cycles
uint32 reference_pick_and_place_count  # counted the way the authors' code counts
PhaseTime[] phase_times
# Plan quality (segman_ros/core/quality.py), appended after the fields above.
uint32 obstacle_relocations            # pick-and-places that moved an obstacle out of the way
float64 goal_object_path_length        # m, the goal object's path while carried
float64 object_path_length             # m, the paths of all carried objects (goal object included)
float64 agent_path_length              # m, the agent's path over the whole trajectory
float64 trajectory_duration            # s, the trajectory's duration (its last time_from_start)
float64 min_displacement               # m, smallest pick-to-place distance of one pick-and-place; 0 without any
float64 median_displacement            # m, median pick-to-place distance per pick-and-place; 0 without any
