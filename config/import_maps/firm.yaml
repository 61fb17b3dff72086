# Column mapping of the NCSU FIRM flight computer's CSV logs (AirbrakesV2 launch_data):
#   parachute-ros import-csv LOG.csv --map firm --out BAG
# Sensors: TDK ICM-45686 accelerometer + gyroscope, Bosch BMP581 barometer, ~91 Hz.
# Columns used: timestamp_seconds (FIRM clock, s: kept as the bag's time axis), pressure_pascals (Pa),
# raw_acceleration_{x,y,z}_gs (specific force in g, +1 g up at rest), raw_angular_rate_{x,y,z}_deg_per_s,
# state_letter (AirbrakesV2's flight state: S standby, M motor burn, C coast, F free fall = the whole
# descent, L landed). The board's axes are taken as they are; which of them is the airframe
# (symmetry) axis differs per flight: `parachute-ros calibrate BAG` finds it from the pad or the descent.
description: "NCSU FIRM flight computer (ICM-45686 IMU in g and deg/s, BMP581 barometer in Pa)"
csv:
  delimiter: ","
time:
  column: timestamp_seconds
  unit: s
  duplicates: first
imu:
  accel:
    unit: g
    x: raw_acceleration_x_gs
    y: raw_acceleration_y_gs
    z: raw_acceleration_z_gs
  gyro:
    unit: deg/s
    x: raw_angular_rate_x_deg_per_s
    y: raw_angular_rate_y_deg_per_s
    z: raw_angular_rate_z_deg_per_s
baro:
  column: pressure_pascals
  unit: Pa
state:
  column: state_letter
  topic: /logger/state
