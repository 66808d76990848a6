rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - plan_0002_20261215_173032_520493434_0.mcap
  duration:
    nanoseconds: 356220588
  starting_time:
    nanoseconds_since_epoch: 1797355832163849357
  message_count: 5
  topics_with_message_count:
  - topic_metadata:
      name: /scene
      type: segman_msgs/msg/Scene
      serialization_format: cdr
      offered_qos_profiles: &id004
      - history: keep_last
        depth: 1
        reliability: reliable
        durability: transient_local
        deadline: &id001
          sec: 0
          nsec: 0
        lifespan: &id002
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration: &id003
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_dca2554029c4fc2999681dae0492eafeddf8cca47a1f6669aadbece49886c0c3
    message_count: 1
  - topic_metadata:
      name: /segman_planner/plan/_service_event
      type: segman_msgs/srv/PlanManipulation_Event
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline: *id001
        lifespan: *id002
        liveliness: automatic
        liveliness_lease_duration: *id003
        avoid_ros_namespace_conventions: false
      type_description_hash: ''
    message_count: 2
  - topic_metadata:
      name: /trajectory
      type: trajectory_msgs/msg/JointTrajectory
      serialization_format: cdr
      offered_qos_profiles: *id004
      type_description_hash: RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
    message_count: 1
  - topic_metadata:
      name: /markers
      type: visualization_msgs/msg/MarkerArray
      serialization_format: cdr
      offered_qos_profiles: *id004
      type_description_hash: RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf
    message_count: 1
  compression_format: ''
  compression_mode: ''
  files:
  - path: plan_0002_20261215_173032_520493434_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797355832163849357
    duration:
      nanoseconds: 356220588
    message_count: 5
  custom_data:
    segman_version: 0.1.0
    git_commit: 8db68cfc685a038191f764f1818e54cb89c498d4
    request_id: '2'
    seed: '2'
    parameters: '{"seed": 0, "time_limit": 60.0, "max_outer_iterations": 20, "subgoal_threshold":
      3, "subgoal_attempts": 3, "pick_attempts": 10, "rrt_step_sizes": [0.2, 0.05,
      0.03], "rrt_step_divisors": [1.0, 2.0, 6.0], "rrt_time_limit": 1.0, "rrt_iteration_rate":
      50000.0, "rrt_wall_factor": 4.0, "clearance": 0.0, "rrt_clearance": 0.002, "reach_slack":
      0.0, "tight_retry": true, "contact_shrink": 0.01, "tight_first_share": 0.5,
      "tight_attempt_share": 0.5, "tight_restarts": 4, "motion_step": 0.002, "path_resolution":
      0.05, "prescreen_depth": 0.05, "resample_factor": 2, "contact_margin": -0.0009,
      "lattice_search": true, "lattice_share": 0.5, "lattice_step": 0.5, "lattice_goal_weight":
      1.0, "lattice_max_states": 20000, "lattice_reach": 4.0, "lattice_first": false,
      "lattice_first_windows": 50, "optimizer_step_length": 0.1, "optimizer_max_steps":
      60, "optimizer_max_iterations": 200, "optimizer_tolerance": 1e-06, "collision_margin":
      0.002, "position_weight": 10.0, "subsets_per_batch": 2, "depth_threshold": 3,
      "max_subset_size": 4, "cluster_margin": 0.5, "dtw_threshold": 0.25, "alpha":
      0.3, "gamma": 0.8, "max_expansions": 50, "children_kept": 3, "log_window": 3.0,
      "log_cell": 0.1, "placement_samples": 8, "reference_node_score": true, "refine":
      true, "check_resolution": 0.005, "check_tolerance": 0.001, "phase1": {"contact_spacing":
      0.005, "fine_spacing": 0.001, "backoff_extra": 0.001, "backoff_turns": [0.0,
      30.0, -30.0, 60.0, -60.0], "run_share": 0.25, "run_fine_points": 60, "refine_step":
      0.005, "score_samples": 40, "ahead_samples": 60, "heading_lookahead": 4, "pick_guide_length":
      1.0, "reach_fine_cell": 0.005, "reach_margin": 0.3, "reach_step": 0.12, "centre_cap":
      0.15, "blocker_extra": 0.01, "escape_tries": 4, "escape_min": 0.05, "escape_max":
      0.25, "lift_extra": 0.003, "region_targets": 6, "route_candidates": 3, "route_spacing":
      0.1, "route_step": 0.02, "route_ring_stride": 4, "route_enough": 4, "subgoal_shift":
      0.05, "subgoal_shift_step": 0.002, "shift_contacts": 6, "shift_progress": 0.5,
      "shift_from_iteration": 2, "free_max": 0.8, "free_gain": 1.5, "free_grasps":
      4, "hall_route_cell": 0.04, "hall_room_penalty": 4.0, "route_cell": 0.03, "route_nodes":
      250000, "route_room_penalty": 1.0, "route_reach": 0.5, "route_stretch": 1.6,
      "route_centre_iterations": 30, "route_time_share": 0.05, "route_gain": 2, "route_shorter":
      0.02}, "phase2": {"min_move": 0.03, "contact_gap": 1e-06, "same_place": 0.02,
      "carry_tries": 2, "pair_cell": 0.02, "fine_grid_cell": 0.005, "pair_fine_cell":
      0.004, "pair_contacts": 3, "pair_spread": 0.15, "room_search": 8, "soft_end_candidates":
      400, "line_step": 0.02, "approach_rrt_limit": 0.5, "dtw_points": 50, "approach_step_factor":
      4.0, "candidate_limit": 8, "coarse_cell": 0.1, "grid_max_margin": 6.0, "grid_seed_margin":
      1.0, "grid_seed_reach": 0.3, "band_min_nodes": 1000000, "band_block": 8, "band_width":
      3, "coarse_test_cell": 0.04, "walk_margin": 3.0, "hall_band_min_area": 30.0},
      "optimizer": {"horizons": [12, 24, 48], "agent_slots": 4, "object_slots": 4,
      "contact_slots": 8, "cost_scale": 100.0, "touch_band": 0.2, "timing_spacing":
      0.01, "step_clearance_factor": 1.6, "min_step_length": 0.01, "verify_step":
      0.005, "straight_spacing": 0.01, "straight_check_step": 0.001}, "refinement":
      {"deadline_reserve": 0.1, "connect_tries": 16, "offsets_tried": 3, "shortcut_tries":
      8, "rrt_time_limit": 0.25, "goal_inset": 0.02, "screen_step": 0.03, "check_speed":
      5.0, "min_saving": 0.1, "corner_tries": 12, "corner_snap": 10.0, "rounds": 4,
      "small_move": 0.001, "tries_per_move": 1}, "caches": {"optimizer_structures":
      32, "optimizer_steps": 8, "contact_solvers": 8, "wall_grids": 17, "static_free_grids":
      1024, "reach_maps": 8, "search_entries": 256, "search_grid_bytes": 268435456,
      "hall_grids": 4, "hall_grid_bytes": 67108864}}'
    node_parameters: '{"joint_names": ["agent_x", "agent_y"], "max_velocity": 0.5,
      "max_acceleration": 1.0, "frame_id": "map", "record": true, "bag_dir": "/tmp/segman_samples_t0ug08z1/bags",
      "queue_size": 0, "worker_start_timeout": 20.0, "worker_memory_mb": 3072}'
  ros_distro: jazzy
