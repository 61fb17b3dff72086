# Parameters of the descent estimator (UKF): the ROS 2 parameter file of the
# `descent_estimator` node and the --config of `parachute-ros estimate` (the same file).
# Every value here is the built-in default; names, meanings, units and ranges are in
# msg_docs/estimator.md and parachute_ros/core/estimation/params.py. Unknown names are refused
# by `parachute-ros estimate`; the node logs a warning and ignores them.
# Process-noise terms are white-noise densities (std per sqrt(s)): a prediction over dt adds
# the variance value^2 * dt to that state. Angles in rad unless the name ends in _deg.
/**/descent_estimator:           # any namespace (a launch file's namespace argument)
  ros__parameters:
    # ---- general -----------------------------------------------------------
    # sensors fused: imu_baro, baro_only (no IMU states), imu_only (no baro-bias state; altitude
    # from initial.altitude_m) [imu_baro | baro_only | imu_only]
    mode: imu_baro
    # ---- model -------------------------------------------------------------
    # apparent mass used by the filter: paper (constant k11=1.3, k33=2.0, Yavuz Fig. 4),
    # potential_flow (k11=0.81, k33=2.14), constant (model.k11, model.k33) or system (as in the
    # system file, variable tables iterate per sigma point) [paper | potential_flow | constant |
    # system]
    model.apparent_mass: paper
    # k11 with model.apparent_mass = constant [0 .. 20]
    model.k11: 1.3
    # k33 with model.apparent_mass = constant [0 .. 20]
    model.k33: 2.0
    # Polpitye time lag of the system file: ignore (filter uses tau = 0) or pade (Pade states for
    # the lagged canopy velocity, of order model.pade_order; only when the system has tau > 0)
    # [ignore | pade]
    model.time_lag: ignore
    # order of the Pade approximation of the lag with model.time_lag = pade: 1 (states lag_uc,
    # lag_w; phase -2 atan(w tau / 2), 2.8 % short of the delay's -w tau at w tau = 0.6) or 2 (also
    # lag_uc_rate, lag_w_rate; 0.03 % short at w tau = 0.6) [1 .. 2]
    model.pade_order: 1
    # largest substep of the prediction, s [0.0001 .. 0.2]
    model.max_step_s: 0.01
    # integrator of the prediction: rk4 (classical, 4 model evaluations per substep) or heun (2nd
    # order, 2 evaluations: half the prediction cost; see docs/performance.md for the difference it
    # makes) [rk4 | heun]
    model.integrator: rk4
    # estimate a multiplicative scale on the canopy force (state log_drag_scale) to absorb a wrong
    # drag area
    model.estimate_drag_scale: true
    # model-error accelerations dist_u, dist_w, dist_q as Gauss-Markov states, in the prediction and
    # the accelerometer model
    model.disturbance_states: true
    # estimate ln(k11/k11_config) and ln(k33/k33_config) as random-walk states (constant-coefficient
    # model with learned coefficients)
    model.estimate_apparent_mass: true
    # carry the gyro scale-factor error as a consider (Schmidt) state gyro_scale: std
    # gyro.scale_error_std, never updated, so its correlation over time enters the covariance
    # without the state soaking up model error; replaces the per-sample scale-error variance
    model.consider_gyro_scale: true
    # estimate the vertical wind wind_up (m/s, up) as a first-order Gauss-Markov state
    # (wind.up_std, wind.tau_s): the air's vertical motion moves the store's inertial descent rate
    # (what the barometer sees) on 10 s scales while drag holds its speed relative to the air at
    # the model's trim
    model.vertical_wind: true
    # ---- initial -----------------------------------------------------------
    # altitude used in imu_only mode, m MSL [-1000 .. 32000]
    initial.altitude_m: 1000.0
    # its standard deviation (imu_only), m [0.1 .. 10000]
    initial.altitude_std_m: 200.0
    # pitch std after initialisation (accelerometer tilt, or 0 without IMU): covers the angle of
    # attack at release [0.1 .. 90]
    initial.theta_std_deg: 10.0
    # std of the initial velocity direction of O from the vertical (the steady-descent assumption
    # holds it at 0): covers a start in a swinging descent [0 .. 90]
    initial.flight_path_std_deg: 10.0
    # initial gyro bias std, rad/s [1e-06 .. 1]
    initial.gyro_bias_std: 0.01
    # initial std of log_drag_scale [0.0001 .. 2]
    initial.drag_scale_std: 0.1
    # ---- process_noise -----------------------------------------------------
    # altitude rate noise, m/s/sqrt(Hz) [0 .. 100]
    process_noise.altitude: 0.02
    # gyro bias random walk, rad/s/sqrt(s); the bias_random_walk of the ICM-42688-P profile
    # (config/sensors/icm42688p.yaml; assumed there, the data sheet gives no bias instability) [0 ..
    # 1]
    process_noise.gyro_bias: 2.0e-05
    # accelerometer bias random walk (body x and z), m/s^2/sqrt(s); the bias_random_walk of the
    # ICM-42688-P profile (config/sensors/icm42688p.yaml; assumed there) [0 .. 10]
    process_noise.accel_bias: 0.0001
    # random walk of log_drag_scale, 1/sqrt(s) [0 .. 1]
    process_noise.drag_scale: 0.005
    # ---- disturbance -------------------------------------------------------
    # stationary std of dist_u, dist_w, dist_q: motion (disturbance.u_std, w_std, q_std as floors
    # and, in quadrature, the rms change of the model's accelerations when k11 or k33 changes by
    # disturbance.motion_variation, along the filter model's own descent released at
    # disturbance.reference_pitch_deg; core/estimation/budget.py) or fixed (the three values
    # themselves; raise them to 0.15, 0.05, 0.05 for a fixed budget sized for the hemispherical)
    # [motion | fixed]
    disturbance.budget: motion
    # relative change of k11 / k33 whose effect on the accelerations along the reference descent
    # sizes the budget; 0.0225: the hemispherical model error along the true paths (0.23, 0.055
    # m/s^2, 0.057 rad/s^2 rms) against the sensitivity there (msg_docs/estimator.md) [0 .. 5]
    disturbance.motion_variation: 0.0225
    # release tilt of the reference descent, deg [-89 .. 89]
    disturbance.reference_pitch_deg: 10.0
    # stationary std of dist_u (the floor with disturbance.budget motion: model error the apparent
    # mass does not explain; about the cruciform 4:1's own u' error along its truth, 0.003 with the
    # motion term; sized for calm air: raise it in turbulence), m/s^2 [0 .. 100]
    disturbance.u_std: 0.002
    # stationary std of dist_w (the floor with disturbance.budget motion; the cruciform 4:1's own w'
    # error 0.0002, rounded up), m/s^2 [0 .. 100]
    disturbance.w_std: 0.0005
    # stationary std of dist_q (the floor with disturbance.budget motion; above the cruciform 4:1's
    # own q' error 0.0004: below 0.002 an imu_only filter's descent rate is overconfident, its speed
    # being seen through the model's swing only), rad/s^2 [0 .. 100]
    disturbance.q_std: 0.002
    # ---- wind --------------------------------------------------------------
    # stationary std of wind_up, also its initial std at every (re)initialisation, m/s (the 3-D
    # filter's wind_up_std) [0 .. 20]
    wind.up_std: 0.7
    # correlation time of wind_up, s (the 3-D filter's wind_tau_s) [0.1 .. 10000]
    wind.tau_s: 10.0
    # ---- accel -------------------------------------------------------------
    # accelerometer noise per sample when the message gives no covariance, m/s^2 [1e-06 .. 100]
    accel.noise_std: 0.05
    # an IMU sample with an accelerometer axis at or beyond this magnitude is refused
    # (saturated: the sensor clipped); 0: off (parachute-ros calibrate finds the limit from the
    # log's flat tops), m/s^2 [0 .. 1e5]
    accel.saturation_mps2: 0.0
    # ---- gyro --------------------------------------------------------------
    # gyro noise per sample when the message gives no covariance, rad/s [1e-07 .. 10]
    gyro.noise_std: 0.003
    # gyro scale-factor error (fraction): adds (value * measured pitch rate)^2 to the gyro variance;
    # 0.005 = the +-0.5 % tolerance of consumer MEMS gyros (ICM-42688-P data sheet) [0 .. 0.5]
    gyro.scale_error_std: 0.005
    # an IMU sample with a gyro axis at or beyond this magnitude is refused (saturated: pinned
    # at the range); 0: off, rad/s [0 .. 1e4]
    gyro.saturation_rps: 0.0
    # ---- baro --------------------------------------------------------------
    # barometer noise per sample when the message gives no (or zero) variance, Pa [0.001 .. 10000]
    baro.noise_std: 3.0
    # a barometer sample further than this from the median of the last 0.5 s of
    # samples is refused (pressure_spike: an ejection charge in the bay, a deployment shock;
    # core/sensors/spikes.py); 0: off, Pa [0 .. 1e6]
    baro.spike_pa: 500.0
    # ---- still -----------------------------------------------------------
    # recognise a store that does not move (specific force about g, no rotation, constant pressure
    # over 2 s; the criteria: core/sensors/still_monitor.py): report it as mode still with zero
    # velocity instead of a descent, start the descent filter at the release; off without a
    # barometer (imu_only)
    still.enabled: true
    # at the release take the per-sample noise of the fused sensors from the still stretch (its
    # last 60 s, at least 5 s; Allan deviation, core/sensors/still_record.py) for accel.noise_std,
    # gyro.noise_std, baro.noise_std: raise (only where it is larger than the configured value,
    # which stays the floor: in flight, flow and vibration add to the sensor's own noise; on two
    # real subscale flights the pad's 0.85-1.1 Pa in place of 3 Pa cut the barometer's NIS in band
    # 0.34-0.55 to 0.13-0.19 under the main), replace, or off; never those the user gave (a value
    # other than the default at start, or set at runtime) nor those the messages carry a
    # covariance for; reported in health()['calibration'] and /diagnostics [raise, replace, off]
    still.calibrate: raise
    # ---- gating ------------------------------------------------------------
    # reject measurements whose NIS exceeds the chi-square quantile
    gating.enabled: true
    # chi-square quantile of the gate (per measurement dimension) [0.5 .. 1]
    gating.probability: 0.9999
    # reset after this many gated samples of one sensor in a row [1 .. 1e+09]
    gating.max_consecutive_rejections: 200
    # ---- health ------------------------------------------------------------
    # length of the NIS ring buffer per sensor [1 .. 1e+07]
    health.nis_window: 1000
    # two-sided chi-square band for the NIS fraction-in-band statistic [0.5 .. 0.9999]
    health.band_probability: 0.95
    # ---- limits ------------------------------------------------------------
    # lower pressure is rejected, Pa [868.1 .. 1e+06]
    limits.min_pressure_pa: 1000.0
    # higher pressure is rejected, Pa [868.1 .. 113900]
    limits.max_pressure_pa: 113000.0
    # a larger gap between stamps resets the filter, s [0.01 .. 3600]
    limits.max_gap_s: 2.0
