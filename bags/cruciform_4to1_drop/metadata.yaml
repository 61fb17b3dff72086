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
      2, "epoch_ns": 1700000000000000000, "storage": "mcap", "force": false, "compress":
      true}'
    parachute_ros.seed: '2'
    parachute_ros.sensor_draws: '{"accel_bias_t0_mps2": [0.05739364416671653, -0.31824579389271723,
      0.17068127464111074], "gyro_bias_t0_radps": [-0.0026738063428294314, -0.004318519625035774,
      -0.015344945896480866], "accel_scale_factor": [-0.005378000532240839, -0.0010124308396185903,
      -0.0024457958099918077], "gyro_scale_factor": [-0.002122351620755045, 0.003464099254854415,
      -0.0012305294460024745], "baro_offset_pa": 54.27748297003735}'
    parachute_ros.sensors: consumer
    parachute_ros.system: cruciform_4to1
  duration:
    nanoseconds: 60000071767
  files:
  - duration:
      nanoseconds: 60000071767
    message_count: 69009
    path: cruciform_4to1_drop.mcap
    starting_time:
      nanoseconds_since_epoch: 1699999999999928233
  message_count: 69009
  relative_file_paths:
  - cruciform_4to1_drop.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1699999999999928233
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
