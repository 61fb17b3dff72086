"""Model-free baseline: what one gets without the parachute model (for comparison only).

* Pitch: a linear Kalman filter on (theta, gyro bias). Prediction integrates the gyro's pitch
  rate (body y, mounting rotation applied as in the UKF), theta += (omega - b) dt; the
  accelerometer tilt atan2(f_x, -f_z) (body axes) corrects it with noise
  ``TILT_STD_DEG``. That tilt is the direction of the specific force, which equals the
  pitch only without acceleration: the limitation the model-based filter removes.
* Vertical: a constant-velocity Kalman filter on (altitude, climb rate) of the barometer, white
  vertical acceleration ``VERTICAL_ACCEL_STD``, measurement = standard-atmosphere
  altitude of the pressure with noise sigma_p / (rho g). Descent rate = -climb rate of the
  sensor (the baseline knows no geometry, so this is the rate of the barometer point).

Initial values: theta from the first accelerometer tilt (std ``initial.theta_std_deg``), bias 0
(``initial.gyro_bias_std``); altitude from the first pressure, rate 0 with std 50 m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

if TYPE_CHECKING:
    from parachute_ros.core.estimation.config import EstimatorConfig

Array = NDArray[np.float64]

TILT_STD_DEG = 5.0  # accelerometer tilt noise of the pitch filter, deg
GYRO_BIAS_RW = 1e-4  # gyro bias random walk, rad/s/sqrt(s)
VERTICAL_ACCEL_STD = 1.0  # white vertical acceleration of the baro filter, m/s^2/sqrt(Hz)


@dataclass(frozen=True)
class BaselineEstimate:
    t: float  # s
    theta: float  # rad (nan before the first IMU sample)
    theta_std: float
    altitude: float  # m MSL of the barometer (nan before the first baro sample)
    altitude_std: float
    descent_rate: float  # m/s, positive down
    descent_rate_std: float


class BaselineEstimator:
    def __init__(self, system: System, cfg: EstimatorConfig) -> None:
        self.r_bs = sensor_from_body(system).T
        self.g = system.gravity_mps2
        self.tilt_var = math.radians(TILT_STD_DEG) ** 2
        self.bias_rw2 = GYRO_BIAS_RW ** 2
        self.acc2 = VERTICAL_ACCEL_STD ** 2
        self.theta0_var = math.radians(cfg.initial.theta_std_deg) ** 2
        self.bias0_var = cfg.initial.gyro_bias_std ** 2
        self.gyro_var = cfg.gyro.noise_std ** 2
        self.baro_var = cfg.baro.noise_std ** 2
        self.xp: Array | None = None  # (theta, bias)
        self.Pp = np.zeros((2, 2))
        self.tp = -math.inf
        self.xb: Array | None = None  # (altitude, climb rate)
        self.Pb = np.zeros((2, 2))
        self.tb = -math.inf

    def _estimate(self, t: float) -> BaselineEstimate:
        nan = math.nan
        th, ths = (nan, nan) if self.xp is None else (float(self.xp[0]),
                                                      math.sqrt(self.Pp[0, 0]))
        if self.xb is None:
            h = hs = dr = drs = nan
        else:
            h, hs = float(self.xb[0]), math.sqrt(self.Pb[0, 0])
            dr, drs = -float(self.xb[1]), math.sqrt(self.Pb[1, 1])
        return BaselineEstimate(t, th, ths, h, hs, dr, drs)

    def process_imu(self, s: ImuSample) -> BaselineEstimate | None:
        f = self.r_bs @ np.asarray(s.accel, dtype=float)
        w = float((self.r_bs @ np.asarray(s.gyro, dtype=float))[1])
        if not (np.all(np.isfinite(f)) and math.isfinite(w) and math.isfinite(s.t)):
            return None
        if s.t <= self.tp:
            return None
        gv = self.gyro_var if s.gyro_cov is None or not any(s.gyro_cov) else max(
            float((self.r_bs @ np.asarray(s.gyro_cov).reshape(3, 3) @ self.r_bs.T)[1, 1]), 0.0)
        tilt = math.atan2(float(f[0]), -float(f[2]))
        if self.xp is None:
            self.xp = np.array([tilt, 0.0])
            self.Pp = np.diag([self.theta0_var, self.bias0_var])
        else:
            dt = s.t - self.tp
            F = np.array([[1.0, -dt], [0.0, 1.0]])
            self.xp = np.array([self.xp[0] + (w - self.xp[1]) * dt, self.xp[1]])
            self.Pp = F @ self.Pp @ F.T + np.diag([gv * dt * dt, self.bias_rw2 * dt])
            y = tilt - self.xp[0]
            s_inn = self.Pp[0, 0] + self.tilt_var
            k = self.Pp[:, 0] / s_inn
            self.xp = self.xp + k * y
            self.Pp = self.Pp - np.outer(k, self.Pp[0, :])
        self.tp = s.t
        return self._estimate(s.t)

    def process_baro(self, s: BaroSample) -> BaselineEstimate | None:
        if not (math.isfinite(s.t) and math.isfinite(s.pressure_pa)) or s.t <= self.tb:
            return None
        lo, hi = (float(atmosphere.pressure(atmosphere.H_MAX_M)),
                  float(atmosphere.pressure(atmosphere.H_MIN_M)))
        if not lo <= s.pressure_pa <= hi:
            return None
        if s.variance_pa2 is not None and not (math.isfinite(s.variance_pa2)
                                               and s.variance_pa2 >= 0.0):
            return None  # a broken variance: the sample is not used (as by the UKF)
        h = float(atmosphere.altitude_from_pressure(s.pressure_pa))
        var_p = s.variance_pa2 if s.variance_pa2 else self.baro_var
        rho_g = float(atmosphere.density_clamped(h)) * self.g
        r = var_p / rho_g**2
        if self.xb is None:
            self.xb = np.array([h, 0.0])
            self.Pb = np.diag([r, 50.0**2])
        else:
            dt = s.t - self.tb
            F = np.array([[1.0, dt], [0.0, 1.0]])
            Q = self.acc2 * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
            self.xb = F @ self.xb
            self.Pb = F @ self.Pb @ F.T + Q
            y = h - self.xb[0]
            s_inn = self.Pb[0, 0] + r
            k = self.Pb[:, 0] / s_inn
            self.xb = self.xb + k * y
            self.Pb = self.Pb - np.outer(k, self.Pb[0, :])
        self.tb = s.t
        return self._estimate(s.t)
