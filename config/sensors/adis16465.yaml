# Analog Devices ADIS16465-1 tactical-grade MEMS IMU module, as an error model for
# parachute_ros.core.sensors.models. Units: accel section in m/s^2, gyro section in rad/s.
# Source: "ADIS16465 Precision MEMS IMU Module Data Sheet", Analog Devices (features list on
# page 1). Values marked [DS] are from that features list; values marked [assumed] are NOT taken
# from the data sheet (its specification table was not re-checked for them) and are
# representative choices for this class of module.
# Conversion of the stability figures: a bias random walk K (unit/sqrt(s)) is chosen so that
# the random walk reaches the quoted in-run bias stability after 100 s (K = B / sqrt(100 s)),
# an approximation; the data sheet quotes the Allan-deviation minimum, not a random walk.
kind: imu
name: ADIS16465-1
datasheet: "Analog Devices ADIS16465 Precision MEMS IMU Module Data Sheet (ADIS16465-1, +-125 deg/s)"
rate_hz: 400.0                 # default output data rate used by make-bag, Hz (device: up to 2 kHz)
rate_jitter_s: 2.0e-5          # [assumed] 1-sigma host time-stamping jitter (20 us, data-ready driven)
has_orientation: false         # no attitude solution -> orientation_covariance[0] = -1
orientation_noise_rad: 0.0
accel:                         # +-8 g
  noise_density: 2.0e-4        # [assumed] (m/s^2)/sqrt(Hz) (about 20 ug/sqrt(Hz), a velocity random walk of 0.012 m/s/sqrt(h))
  bias_sigma: 0.0196           # [assumed] 2 mg turn-on bias after factory calibration -> m/s^2
  bias_random_walk: 3.53e-6    # [DS] in-run bias stability 3.6 ug = 3.53e-5 m/s^2 -> K = 3.53e-5 / sqrt(100)
  scale_factor_sigma: 0.001    # [assumed] 0.1 % after factory calibration
  quantization: 2.452e-3       # [assumed] 16-bit output at 4000 LSB/g -> m/s^2 per LSB (32-bit burst is finer)
  range: 78.45                 # [DS] +-8 g -> m/s^2
gyro:                          # +-125 deg/s (ADIS16465-1)
  noise_density: 4.363e-5      # [DS] angular random walk 0.15 deg/sqrt(h) = 0.0025 (deg/s)/sqrt(Hz) -> rad/s
  bias_sigma: 1.745e-3         # [assumed] 0.1 deg/s turn-on bias after factory calibration -> rad/s
  bias_random_walk: 9.70e-7    # [DS] in-run bias stability 2 deg/h = 9.70e-6 rad/s -> K = 9.70e-6 / sqrt(100)
  scale_factor_sigma: 0.001    # [assumed] 0.1 % after factory calibration
  quantization: 1.091e-4       # [assumed] 16-bit output at 160 LSB/(deg/s) -> rad/s per LSB
  range: 2.182                 # [DS] +-125 deg/s -> rad/s
