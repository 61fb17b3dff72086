"""Model-free baseline of the 3-D case: an established AHRS plus the barometric altitude filter.

Attitude: the x-io Technologies Fusion AHRS (``imufusion``, Madgwick's revised complementary
filter; no magnetometer, NWU earth frame) on the IMU's own axes, gyro in deg/s and specific
force in g. The tilt is the angle of the symmetry axis (the IMU-axes image of the model's z
axis) from the vertical. The descent rate and altitude come from the planar baseline's
constant-velocity Kalman filter on the barometric altitude
(:func:`..estimator.baseline_series._recursions`, its barometer branch), with white vertical
acceleration ``vertical_accel_std`` (m/s^2/sqrt(Hz), the planar default 1.0).
"""

from __future__ import annotations

import math

import imufusion
import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.evaluation.baseline_series import _recursions
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System

Array = NDArray[np.float64]
G_STD = 9.80665  # m/s^2 per g (the AHRS's unit)


def ahrs_tilt(system: System, t: Array, accel: Array, gyro: Array, *, gain: float = 0.5,
              gyro_range_dps: float = 2000.0) -> Array:
    """Tilt (rad) of the symmetry axis at every IMU sample from the Fusion AHRS."""
    settings = imufusion.AhrsSettings()
    settings.convention = imufusion.CONVENTION_NWU
    settings.gain = gain
    settings.gyroscope_range = gyro_range_dps
    settings.acceleration_rejection = 10.0
    settings.magnetic_rejection = 0.0
    period = max(float(np.median(np.diff(t))), 1e-4)
    settings.sample_rate = 1.0 / period
    settings.rejection_timeout = 5.0  # s
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    axis = sensor_from_body(system) @ np.array([0.0, 0.0, -1.0])  # store axis (up), IMU axes
    out = np.full(t.size, math.nan)
    g_dps = np.degrees(gyro)
    a_g = accel / G_STD
    t_prev = t[0] - period
    for k in range(t.size):
        dt = t[k] - t_prev
        if dt > 0.0:
            ahrs.set_sample_period(float(dt))
            ahrs.update_no_magnetometer(np.ascontiguousarray(g_dps[k]), np.ascontiguousarray(a_g[k]))
            t_prev = t[k]
        w, x, y, z = ahrs.get_quaternion()
        # the up component of R(q) axis (third row of the rotation matrix)
        up = (2.0 * (x * z - w * y) * axis[0] + 2.0 * (y * z + w * x) * axis[1]
              + (1.0 - 2.0 * (x * x + y * y)) * axis[2])
        out[k] = math.acos(min(1.0, max(-1.0, up)))
    return out


def baro_rate(system: System, t: Array, pressure: Array, variance: Array, *,
              vertical_accel_std: float = 1.0) -> tuple[Array, Array]:
    """(altitude (m), descent rate (m/s, down +)) at every pressure sample."""
    h = np.asarray(atmosphere.altitude_from_pressure(pressure), dtype=float)
    rho_g = np.asarray(atmosphere.density_clamped(h), dtype=float) * system.gravity_mps2
    r = np.broadcast_to(np.asarray(variance, dtype=float), h.shape) / rho_g**2
    n = t.size
    prm = np.array([1.0, 1.0, 1.0, 0.0, vertical_accel_std**2])
    rows, produced = _recursions(np.ones(n, dtype=np.int64), np.ascontiguousarray(t, dtype=float), np.zeros(n),
                                 np.zeros(n), np.zeros(n), np.ascontiguousarray(h), np.ascontiguousarray(r),
                                 np.ones(n, dtype=np.bool_), prm)
    alt = np.where(produced, rows[:, 3], math.nan)
    rate = np.where(produced, rows[:, 5], math.nan)
    return alt, rate
