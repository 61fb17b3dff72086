# TDK InvenSense ICM-42688-P consumer-grade MEMS IMU (6-axis), as an error model for
# parachute_ros.core.sensors.models. Units: accel section in m/s^2, gyro section in rad/s.
# Source: "ICM-42688-P Datasheet, High Precision 6-Axis MEMS MotionTracking Device",
# TDK InvenSense document DS-000347 (revision 1.7). Values marked [DS] are data-sheet figures
# (features list / Tables 1-2); values marked [assumed] are NOT in the data sheet and are
# representative choices that the data sheet does not specify.
# The data sheet's "±" tolerances are used as 1-sigma spreads (conservative).
kind: imu
name: ICM-42688-P
datasheet: "TDK InvenSense ICM-42688-P Datasheet DS-000347 rev 1.7"
rate_hz: 400.0                 # default output data rate used by make-bag, Hz (device: 12.5 Hz .. 32 kHz)
rate_jitter_s: 5.0e-5          # [assumed] 1-sigma host time-stamping jitter (50 us, SPI read on interrupt)
has_orientation: false         # the part outputs no attitude solution -> orientation_covariance[0] = -1
orientation_noise_rad: 0.0
accel:                         # full scale +-16 g, 16-bit output
  noise_density: 6.865e-4      # [DS] 70 ug/sqrt(Hz) * 9.80665e-6 (m/s^2)/ug -> (m/s^2)/sqrt(Hz)
  bias_sigma: 0.196            # [DS] zero-g offset initial tolerance +-20 mg (board level) -> m/s^2
  bias_random_walk: 1.0e-4     # [assumed] (m/s^2)/sqrt(s); the data sheet gives no bias instability
  scale_factor_sigma: 0.005    # [DS] sensitivity initial tolerance +-0.5 %
  quantization: 4.788e-3       # [DS] 2048 LSB/g at +-16 g -> 9.80665/2048 m/s^2 per LSB
  range: 156.9                 # [DS] +-16 g full scale -> m/s^2
gyro:                          # full scale +-500 dps, 16-bit output
  noise_density: 4.887e-5      # [DS] rate noise 2.8 mdps/sqrt(Hz) -> (rad/s)/sqrt(Hz)
  bias_sigma: 8.727e-3         # [DS] initial ZRO tolerance +-0.5 dps (board level) -> rad/s
  bias_random_walk: 2.0e-5     # [assumed] (rad/s)/sqrt(s); the data sheet gives no bias instability
  scale_factor_sigma: 0.005    # [DS] sensitivity scale factor tolerance +-0.5 %
  quantization: 2.665e-4       # [DS] 65.5 LSB/dps at +-500 dps -> (1/65.5) deg/s in rad/s
  range: 8.727                 # [DS] +-500 dps full scale -> rad/s
