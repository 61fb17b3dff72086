"""Topic names, frame ids and the layout of the ground-truth and reference topics.

Documented for users in ``msg_docs/bags.md``; keep the two in step. Numeric truth topics are
``geometry_msgs/msg/Vector3Stamped`` (plottable by field in Foxglove and PlotJuggler without
custom message definitions); :data:`TRUTH_VECTORS` names the quantity in x, y and z (SI units,
angles in rad; ``None`` = always 0).
"""

from __future__ import annotations

IMU_TOPIC = "/imu/data"
BARO_TOPIC = "/baro"
TRUTH_ODOMETRY = "/truth/odometry"
TRUTH_PITCH = "/truth/pitch"
TRUTH_ALPHA = "/truth/angle_of_attack"
TRUTH_DESCENT = "/truth/descent_rate"
TRUTH_APPARENT_MASS = "/truth/apparent_mass"
TRUTH_ACCEL_BIAS = "/truth/accel_bias"
TRUTH_GYRO_BIAS = "/truth/gyro_bias"
REFERENCE_SPEED = "/reference/speed"
REFERENCE_HEIGHT = "/reference/height"
ALTOS_ACCEL = "/altos/acceleration"
ALTOS_STATE = "/altos/state"
LOGGER_STATE = "/logger/state"  # a logger's own flight state (import-csv ``state``), String at changes
GPS_FIX = "/gps/fix"

IMU_FRAME = "imu_link"
BARO_FRAME = "baro_link"
WORLD_FRAME = "world"  # ENU: x east (the model's x_E), y north, z up (altitude above MSL)
ORIGIN_FRAME = "model_origin"  # at the model origin O on the axis, axes of the store frame S (FLU)
GPS_FRAME = "gps_link"

# Stamps of synthetic bags: simulation time t = 0 is this instant (2023-11-14T22:13:20Z).
SYNTHETIC_EPOCH_NS = 1_700_000_000 * 1_000_000_000

TRUTH_VECTORS: dict[str, tuple[str | None, str | None, str | None]] = {
    TRUTH_PITCH: ("theta", "q", "q_dot"),  # rad, rad/s, rad/s^2
    TRUTH_ALPHA: ("alpha", None, None),  # rad, angle of attack of the canopy point
    TRUTH_DESCENT: ("descent_rate", "lateral_velocity", "speed"),  # m/s (down +), m/s (east +), m/s
    TRUTH_APPARENT_MASS: ("k11", "k33", "delta"),  # -, -, acceleration modulus (-)
}

# the sensor model's biases (turn-on value + random walk) in the IMU's own axes, frame imu_link
TRUTH_SENSOR_VECTORS: dict[str, tuple[str, str, str]] = {
    TRUTH_ACCEL_BIAS: ("imu_accel_bias_x", "imu_accel_bias_y", "imu_accel_bias_z"),  # m/s^2
    TRUTH_GYRO_BIAS: ("imu_gyro_bias_x", "imu_gyro_bias_y", "imu_gyro_bias_z"),  # rad/s
}

REFERENCE_VECTORS: dict[str, tuple[str | None, str | None, str | None]] = {
    REFERENCE_SPEED: ("vertical_speed", None, None),  # m/s, positive up (logger's own estimate)
    REFERENCE_HEIGHT: ("height_agl", "altitude_msl", None),  # m, m (logger's barometric values)
}

# Topics of 3-D drops only (make-bag with a spin, coning or wind option; docs in msg_docs/bags.md)
TRUTH_CONING = "/truth/coning"
TRUTH_WIND = "/truth/wind"
TRUTH_ACCELERATION = "/truth/acceleration"
TRUTH_ANGULAR_ACCELERATION = "/truth/angular_acceleration"
TRUTH_VECTORS_3D: dict[str, tuple[str, str, str]] = {
    TRUTH_CONING: ("alpha_t", "tilt", "spin_rate"),  # rad, rad, rad/s (about the store's upward axis)
    TRUTH_WIND: ("wind_east", "wind_north", "wind_up"),  # m/s, ENU, frame world
}
# inertial acceleration of the origin O and angular acceleration, in the store frame S (model_origin)
TRUTH_ACCEL_VECTORS_3D: dict[str, tuple[str, str, str]] = {
    TRUTH_ACCELERATION: ("accel_x", "accel_y", "accel_z"),  # m/s^2
    TRUTH_ANGULAR_ACCELERATION: ("angular_accel_x", "angular_accel_y", "angular_accel_z"),  # rad/s^2
}
