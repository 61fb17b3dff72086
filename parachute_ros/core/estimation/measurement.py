"""Measurement models hx (docs/model.md §9), for states of shape ``(..., n)``.

* ``accel``: specific force f = a_P - g at the IMU point P (lever arm from
  :func:`kinematics.imu_point_body`), body x and z components, plus the accelerometer bias
  states. The accelerations are the model's own, evaluated from the state at each sigma point
  with :meth:`ProcessModel.accelerations`. The measured vector is rotated from the sensor frame
  into body axes with the mounting rotation; the out-of-plane (body y) component is not used.
* ``gyro``: body-y component of the rotated gyro vector = q + gyro_bias, times
  (1 + gyro_scale) with the consider state of ``model.consider_gyro_scale``; without that state
  its variance adds (gyro.scale_error_std * measured rate)^2 for the scale-factor error. The out-of-plane
  components (roll and yaw rates) lie outside the planar model and are ignored.
* ``baro``: standard-atmosphere pressure at the IMU point (the barometer is taken to sit on the
  IMU board) plus the baro bias: p(h + x_P sin(theta) - z_P cos(theta)) + baro_bias.
* ``orientation``: the wrapped difference theta - theta_measured (the measurement is 0), so the
  innovation never jumps by 2 pi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.process import ProcessModel
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import specific_force_body

Array = NDArray[np.float64]


def wrap_angle(a: Array) -> Array:
    """Angle(s) wrapped into [-pi, pi)."""
    return np.mod(a + np.pi, 2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class MeasurementModel:
    process: ProcessModel
    imu_point: Array  # (x_P, y_P, z_P) in body axes from O, m

    def accel(self, x: Array) -> Array:
        lo = self.process.layout
        ud, wd, qd = self.process.body_accelerations(x)
        f = specific_force_body(x[..., lo.theta], x[..., lo.u], x[..., lo.w], x[..., lo.q],
                                ud, wd, qd, self.imu_point, self.process.params.g)
        bx = x[..., lo.index("accel_bias_x")]
        bz = x[..., lo.index("accel_bias_z")]
        return np.stack([f[0] + bx, f[2] + bz], axis=-1)

    def gyro(self, x: Array) -> Array:
        lo = self.process.layout
        i_s = lo.optional("gyro_scale")
        q = x[..., lo.q] if i_s is None else (1.0 + x[..., i_s]) * x[..., lo.q]
        return np.stack([q + x[..., lo.index("gyro_bias")]], axis=-1)

    def baro_altitude(self, x: Array) -> Array:
        """Altitude of the barometer (IMU point), m MSL."""
        lo = self.process.layout
        th = x[..., lo.theta]
        xp, zp = float(self.imu_point[0]), float(self.imu_point[2])
        return x[..., lo.altitude] + xp * np.sin(th) - zp * np.cos(th)

    def baro(self, x: Array) -> Array:
        lo = self.process.layout
        p = atmosphere.pressure_clamped(self.baro_altitude(x))
        return np.stack([p + x[..., lo.index("baro_bias")]], axis=-1)

    def orientation(self, x: Array, theta_measured: float) -> Array:
        lo = self.process.layout
        return np.stack([wrap_angle(x[..., lo.theta] - theta_measured)], axis=-1)
