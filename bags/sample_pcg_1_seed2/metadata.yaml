rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - plan_0002_20261213_215419_099270972_0.mcap
  duration:
    nanoseconds: 4
  starting_time:
    nanoseconds_since_epoch: 1797198859099041791
  message_count: 5
  topics_with_message_count:
  - topic_metadata:
      name: /segman_planner/scene
      type: segman_msgs/msg/Scene
      serialization_format: cdr
      offered_qos_profiles: &id001
      - history: keep_last
        depth: 1
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7149a0e59bc612b30c5771b884225c7508fe8195a3e3d39c1b35ff8c00b5cd73
    message_count: 1
  - topic_metadata:
      name: /segman_planner/plan/request
      type: segman_msgs/srv/PlanManipulation_Request
      serialization_format: cdr
      offered_qos_profiles: *id001
      type_description_hash: RIHS01_bf3a7ffb9ff864d8755d8a0c23d586d99ecc03a03ea4a2e600af869e8e1c65af
    message_count: 1
  - topic_metadata:
      name: /segman_planner/plan/response
      type: segman_msgs/srv/PlanManipulation_Response
      serialization_format: cdr
      offered_qos_profiles: *id001
      type_description_hash: RIHS01_3650e3ce07cc5445e3da347a7d0aefce4741262adbd749452bc5077de99822d4
    message_count: 1
  - topic_metadata:
      name: /segman_planner/trajectory
      type: trajectory_msgs/msg/JointTrajectory
      serialization_format: cdr
      offered_qos_profiles: *id001
      type_description_hash: RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
    message_count: 1
  - topic_metadata:
      name: /segman_planner/markers
      type: visualization_msgs/msg/MarkerArray
      serialization_format: cdr
      offered_qos_profiles: *id001
      type_description_hash: RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf
    message_count: 1
  compression_format: ''
  compression_mode: ''
  files:
  - path: plan_0002_20261213_215419_099270972_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797198859099041791
    duration:
      nanoseconds: 4
    message_count: 5
  custom_data:
    segman_version: 0.1.0
    request_id: '2'
    seed: '2'
    parameters: '{"seed": 0, "time_limit": 60.0, "max_outer_iterations": 20, "subgoal_threshold":
      3, "subgoal_attempts": 3, "pick_attempts": 10, "rrt_step_sizes": [0.2, 0.05,
      0.03], "rrt_step_divisors": [1.0, 2.0, 6.0], "rrt_time_limit": 1.0, "rrt_clearance":
      0.002, "path_resolution": 0.05, "prescreen_depth": 0.05, "resample_factor":
      2, "optimizer_step_length": 0.1, "optimizer_max_steps": 60, "optimizer_max_iterations":
      200, "optimizer_tolerance": 1e-06, "collision_margin": 0.002, "position_weight":
      10.0, "subsets_per_batch": 2, "depth_threshold": 3, "max_subset_size": 4, "cluster_margin":
      0.5, "dtw_threshold": 0.25, "alpha": 0.3, "gamma": 0.8, "max_expansions": 50,
      "children_kept": 3, "log_window": 3.0, "log_cell": 0.1, "placement_samples":
      8, "reference_node_score": true, "check_resolution": 0.005, "check_tolerance":
      0.001}'
    node_parameters: '{"joint_names": ["agent_x", "agent_y"], "max_velocity": 0.5,
      "max_acceleration": 1.0, "frame_id": "map", "record": true, "bag_dir": "/tmp/segman_samples_p2zj5kes/bags",
      "queue_size": 0, "worker_start_timeout": 20.0}'
  ros_distro: jazzy
