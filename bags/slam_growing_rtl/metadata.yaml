rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    cov_accel.backend: rtl
    cov_accel.command: cov_accel_make_bags --backend rtl --only growing
    cov_accel.sequence: growing
    cov_accel.slam_config: '{"dt": 0.03333333333333333, "features_per_frame": 64,
      "first_frame_features": null, "frames": 10, "max_state": 613, "schedule": [8,
      16, 24, 32, 40, 48, 56, 64], "seed": 2, "sigma_a": 6.3, "sigma_alpha": 6.3,
      "sigma_v0": 0.75, "update_features": 12}'
  duration:
    nanoseconds: 4591743994
  files:
  - duration:
      nanoseconds: 4591743994
    message_count: 20
    path: slam_growing_rtl.mcap
    starting_time:
      nanoseconds_since_epoch: 1797057562243571775
  message_count: 20
  relative_file_paths:
  - slam_growing_rtl.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797057562243571775
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 20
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
