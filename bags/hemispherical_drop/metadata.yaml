rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    parachute_ros.apparent_mass: table:illustrative_hemispherical
    parachute_ros.baro_device: MS5611-01BA03
    parachute_ros.baro_rate_hz: '50'
    parachute_ros.epoch_ns: '1700000000000000000'
    parachute_ros.generator: parachute-ros make-bag
    parachute_ros.imu_device: ICM-42688-P
    parachute_ros.imu_mounting_rpy_deg: '[0.0, 0.0, 0.0]'
    parachute_ros.imu_position_m: '[0.0, 0.0, 0.15]'
    parachute_ros.imu_rate_hz: '400'
    parachute_ros.options: '{"duration_s": 60.0, "altitude_m": 1000.0, "initial_pitch_deg":
      10.0, "imu_rate_hz": null, "baro_rate_hz": null, "truth_rate_hz": 100.0, "seed":
      1, "epoch_ns": 1700000000000000000, "storage": "mcap", "force": false, "compress":
      true}'
    parachute_ros.seed: '1'
    parachute_ros.sensor_draws: '{"accel_bias_t0_mps2": [0.4871933211613359, 0.21676508007458048,
      -0.24612611348538305], "gyro_bias_t0_radps": [-0.003936484822923694, -0.0052424325522240686,
      -0.003725699979199034], "accel_scale_factor": [-0.0032015926419933327, 0.001963863577003317,
      -0.001965761918534412], "gyro_scale_factor": [-0.005502239626619827, 0.0012404879784546062,
      0.004301713655830677], "baro_offset_pa": -14.545444577736328}'
    parachute_ros.sensors: consumer
    parachute_ros.system: default
  duration:
    nanoseconds: 60000217379
  files:
  - duration:
      nanoseconds: 60000217379
    message_count: 69009
    path: hemispherical_drop.mcap
    starting_time:
      nanoseconds_since_epoch: 1699999999999782621
  message_count: 69009
  relative_file_paths:
  - hemispherical_drop.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1699999999999782621
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 24001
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
  - message_count: 3001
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
  - message_count: 6001
    topic_metadata:
      name: /truth/odometry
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
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 6001
    topic_metadata:
      name: /truth/pitch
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 6001
    topic_metadata:
      name: /truth/angle_of_attack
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 6001
    topic_metadata:
      name: /truth/descent_rate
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 6001
    topic_metadata:
      name: /truth/apparent_mass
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 6001
    topic_metadata:
      name: /truth/accel_bias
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  - message_count: 6001
    topic_metadata:
      name: /truth/gyro_bias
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
      type: geometry_msgs/msg/Vector3Stamped
      type_description_hash: 
        RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
  version: 9
