rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 1260526827
  starting_time:
    nanoseconds_since_epoch: 1798208316281933197
  message_count: 100
  topics_with_message_count:
    - topic_metadata:
        name: /cov_accel/compute_covariance/_service_event
        type: cov_accel_msgs/srv/ComputeCovariance_Event
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_9220bfaafc69af32c310e5a115fd28d80a160626a37119779ae3389901c5a4c9
      message_count: 100
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - slam_short_rtl_0.mcap
  files:
    - path: slam_short_rtl_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1798208316281933197
      duration:
        nanoseconds: 1260526827
      message_count: 100
  custom_data:
    cov_accel.backend: rtl
    cov_accel.command: "cov_accel_make_bags --backend rtl --only short"
    cov_accel.sequence: short
    cov_accel.slam_config: "{\"dt\": 0.03333333333333333, \"features_per_frame\": 2, \"first_frame_features\": 6, \"frames\": 50, \"max_state\": 97, \"schedule\": [], \"seed\": 1, \"sigma_a\": 6.3, \"sigma_alpha\": 6.3, \"sigma_v0\": 0.75, \"update_features\": 8}"
  ros_distro: jazzy