# ROS-side parameters of the descent_estimator node (the filter's own parameters are in
# config/estimator.yaml, shared with the offline `parachute-ros estimate`).
# Run: descent_estimator --ros-args --params-file config/estimator.yaml \
#          --params-file config/estimator_node.yaml
# Every parameter, its unit and range: msg_docs/topics.md (descent_estimator parameters).
/**/descent_estimator:           # any namespace (a launch file's namespace argument)
  ros__parameters:
    system: default                 # system YAML or preset in config/systems (read-only)
    system_overrides: []            # dotted.key=value strings, as --set of the CLI (read-only)
    node:
      model: pitch_plane            # pitch_plane (planar UKF) | spatial (3-D quaternion UKF, spinning stores; imu_baro) (read-only)
      world_frame: odom             # header.frame_id of odometry, estimate, /tf: ENU, z = altitude above MSL (REP-105)
      child_frame: base_link        # child_frame_id: model origin O, store-frame axes (FLU) (REP-105)
      publish_tf: true              # world_frame -> child_frame on /tf with each estimate message
      output_rate_hz: 0.0           # odometry: 0 = every estimate (one per accepted IMU or baro sample)
      estimate_rate_hz: 50.0        # estimate (DescentEstimate) and /tf at most this often (0: with every odometry)
      marker_rate_hz: 10.0          # estimate/markers (MarkerArray) at most this often (0: none)
      diagnostics_period_s: 1.0     # /diagnostics period, wall clock
      imu_timeout_s: 0.5            # ERROR after this much silence on imu/data (wall clock)
      baro_timeout_s: 1.0           # ERROR after this much silence on baro (wall clock)
      imu_min_rate_hz: 20.0         # WARN outside [min, max] (rate from the header stamps)
      imu_max_rate_hz: 2000.0
      baro_min_rate_hz: 2.0
      baro_max_rate_hz: 500.0
      nis_min_samples: 100          # judge NIS health after this many values per sensor
      nis_mean_warn_ratio: 3.0      # WARN when mean NIS > ratio x measurement dimension
      rejection_warn_fraction: 0.25 # WARN when more of a sensor's samples were rejected in a period
      reset_report_s: 10.0          # a reset keeps the filter status at WARN this long
      input_queue_depth: 500        # best-effort input queue depth (read-only)
      ordering: arrival             # arrival: IMU at once, late baro fused at filter time | stamp (read-only)
      late_baro_tolerance_s: 0.05   # arrival: baro at most this late is fused at the filter time
      ordering_silence_s: 0.25      # an input silent this long stops holding the other's samples
      max_future_s: 1.0             # refuse samples stamped this far ahead of the clock (0: off)
      time_jump_threshold_s: 0.5    # backwards clock jump that resets the filter (read-only)
      imu_frame_id: ''              # required imu/data frame_id ('': learn the first one seen)
      baro_frame_id: ''             # required baro frame_id ('': learn the first one seen)
      max_backlog_s: 1.0            # drop IMU messages that waited longer in the queue (0: never)
