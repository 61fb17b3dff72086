"""Sensor samples as the physics core sees them (no ROS types).

The bag readers and the ROS nodes convert messages into these; the estimator consumes them.
Times are seconds (float) on the measurement clock (header stamps). Vectors are in the IMU sensor
frame (REP-103 FLU of the sensor), accelerations are specific force (REP-145, +g up at rest).
Covariances are 3x3 row-major tuples as in ``sensor_msgs/Imu``; ``None`` means "not given" (use
the configured default); an orientation is ``None`` when the message marks it as not provided
(``orientation_covariance[0] == -1``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class ImuSample:
    t: float  # s
    accel: tuple[float, float, float]  # m/s^2, specific force, sensor frame
    gyro: tuple[float, float, float]  # rad/s, sensor frame
    accel_cov: tuple[float, ...] | None = None  # 9 values, (m/s^2)^2
    gyro_cov: tuple[float, ...] | None = None  # 9 values, (rad/s)^2
    orientation: tuple[float, float, float, float] | None = None  # x, y, z, w of sensor in ENU
    orientation_cov: tuple[float, ...] | None = None  # 9 values, rad^2
    frame_id: str = "imu_link"


@dataclass(frozen=True, slots=True)
class BaroSample:
    t: float  # s
    pressure_pa: float  # Pa, static pressure
    variance_pa2: float | None = None  # Pa^2; None or 0 means unknown
    frame_id: str = "baro_link"
