rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    cov_accel.backend: rtl
    cov_accel.command: cov_accel_make_bags --backend rtl --only short
    cov_accel.sequence: short
    cov_accel.slam_config: '{"dt": 0.03333333333333333, "features_per_frame": 2, "first_frame_features":
      6, "frames": 50, "max_state": 97, "schedule": [], "seed": 1, "sigma_a": 6.3,
      "sigma_alpha": 6.3, "sigma_v0": 0.75, "update_features": 8}'
  duration:
    nanoseconds: 2215879561
  files:
  - duration:
      nanoseconds: 2215879561
    message_count: 100
    path: slam_short_rtl.mcap
    starting_time:
      nanoseconds_since_epoch: 1797057556382058401
  message_count: 100
  relative_file_paths:
  - slam_short_rtl.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797057556382058401
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 100
    topic_metadata:
      name: /cov_accel/compute_covariance/_service_event
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: cov_accel_msgs/srv/ComputeCovariance_Event
      type_description_hash: 
        RIHS01_82b95d3496464eac1ccecc81d7863b20d5b6f3027db8357d14b91d2d0e4a1713
  version: 9
