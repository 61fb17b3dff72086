rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    parachute_ros.epoch_ns: '0'
    parachute_ros.generator: parachute-ros import-csv
    parachute_ros.source: jackpot_launch_3.csv
  duration:
    nanoseconds: 84094348720
  files:
  - duration:
      nanoseconds: 84094348720
    message_count: 15297
    path: jackpot_launch_3.mcap
    starting_time:
      nanoseconds_since_epoch: 779456001430
  message_count: 15297
  relative_file_paths:
  - jackpot_launch_3.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 779456001430
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 7646
    topic_metadata:
      name: /imu/data
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 7646
    topic_metadata:
      name: /baro
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/FluidPressure
      type_description_hash: 
        RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32
  - message_count: 5
    topic_metadata:
      name: /logger/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  version: 9
