rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - plan_0005_20261213_215420_223603029_0.mcap
  duration:
    nanoseconds: 2
  starting_time:
    nanoseconds_since_epoch: 1797198860223480457
  message_count: 3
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
  compression_format: ''
  compression_mode: ''
  files:
  - path: plan_0005_20261213_215420_223603029_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797198860223480457
    duration:
      nanoseconds: 2
    message_count: 3
  custom_data:
    segman_version: 0.1.0
    request_id: '5'
    seed: '-1'
    parameters: '{}'
    node_parameters: '{"joint_names": ["agent_x", "agent_y"], "max_velocity": 0.5,
      "max_acceleration": 1.0, "frame_id": "map", "record": true, "bag_dir": "/tmp/segman_samples_p2zj5kes/bags",
      "queue_size": 0, "worker_start_timeout": 20.0}'
  ros_distro: jazzy
