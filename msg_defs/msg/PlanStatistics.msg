uint32 optimizer_calls
uint32 optimizer_iterations
uint32 rrt_calls
uint32 search_nodes_expanded
uint32 pick_and_place_count            # real grasp-and-release cycles
uint32 reference_pick_and_place_count  # counted the way the authors' code counts
PhaseTime[] phase_times
