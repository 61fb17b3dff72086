# Column mapping for `parachute-ros import-csv LOG.csv --map config/import_maps/example.yaml --out BAG`.
# Every key is shown; only time.column/unit and at least one of imu, baro, reference are needed.
# Units are converted to SI (factors in parachute_ros/bag/csv_import.py, UNITS):
#   time: s ms us ns | pressure: Pa hPa mbar kPa bar psi inHg | accel: m/s^2 m/s2 g mg ft/s^2
#   gyro: rad/s mrad/s deg/s dps | speed: m/s ft/s km/h
# An axis is a column name, "-name" (sign flipped) or {column: name, sign: -1}. The x/y/z axes are
# the IMU's own frame (REP-103 FLU); accelerations are specific force (+1 g up at rest, REP-145).
description: "example logger: time in ms, accelerometer in g (z axis mounted downwards), gyro in deg/s, baro in hPa"
csv:
  delimiter: ","         # default: sniffed among , ; and tab
  comment: "#"           # lines starting with it are skipped (a commented first line may be the header)
  skip_rows: 0           # lines to skip before the header
time:
  column: t_ms
  unit: ms
  epoch_s: 1700000000.0  # added to every stamp: s since 1970 (default 0)
  duplicates: first      # rows repeating a time stamp: keep the first (first) or refuse (error)
imu:
  topic: /imu/data
  frame_id: imu_link
  accel:
    unit: g
    x: ax
    y: "-ay"             # the logger's y axis points right: flip it to FLU
    z: {column: az, sign: -1}   # the logger's z axis points down: flip it to FLU
    variance: 1.0e-4     # (m/s^2)^2 per axis written into the covariance diagonal (0 = unknown)
  gyro:
    unit: deg/s
    x: gx
    y: "-gy"
    z: "-gz"
    variance: 1.0e-6     # (rad/s)^2
baro:
  topic: /baro
  frame_id: baro_link
  column: p_hpa
  unit: hPa
  variance_pa2: 1.44     # Pa^2 (0 = unknown)
reference:
  speed: {column: vz, unit: m/s, sign: 1}   # logger's vertical speed estimate, up + -> /reference/speed
