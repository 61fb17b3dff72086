"""Options of the 3-D quaternion UKF and the filter model built from a system and its IMU.

Noise densities are continuous-time (per sqrt(s)); Q over an interval dt is density^2 dt
(the vertical wind: the Gauss-Markov increment 2 sigma^2 dt / tau). The accelerometer's
model-error term ``accel_model_std`` (m/s^2, per axis) is added to the sensor variance: the
model predicts the specific force, so its error enters the innovation directly.

The model-error defaults (``rate_psd``, ``velocity_psd``, ``accel_model_std``) are sized for real
descents (a section on a shock cord: the live node and a whole-bag run take them as they are; the
phase-by-phase path, :mod:`.phased`, starts from them or the phase's own data, whichever is
larger, and scales them by innovation matching). A synthetic drop, whose truth is the filter's
own model, has far less: :data:`SYNTHETIC_MODEL_ERROR` (its Monte Carlo NEES, docs/estimator3d.md
"Figures"; the defaults are conservative there, NEES 2.4-5.3 against a band of 7.6-12.7).

The barometer offset ``b_p`` is a random walk (``baro_bias_rw``) about a constant sensor offset
(initial std ``baro_bias_std``) by default. With ``baro_bias_tau_s > 0`` it is the static port's
flow error instead: first-order Gauss-Markov, b_p' = -b_p / tau + noise, stationary std
``baro_bias_std`` (Q: 2 sigma^2 dt / tau, as the vertical wind). It then has no constant part:
a constant sensor offset is not separable from the altitude with the barometer alone (both move
the pressure alike), so it stays in the altitude, which is then barometric altitude (a 150 Pa
offset is about 13 m at 1 km; the descent rate and the model's density, 0.1 % per 10 m, do not
notice it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation3d.model import FilterModel
from parachute_ros.core.estimation3d.rhs import (
    N_MPRM,
    P_FREEZE,
    P_H_MAX,
    P_H_MIN,
    P_HEUN_MAX_H,
    P_MAX_STEP,
    P_TAU_A,
    P_TAU_P,
    P_TAU_W,
    P_VARIABLE,
)
from parachute_ros.core.estimation3d.state import IAW, IBA, IBG, IBP, IH, IV, IW, IWUP, N_E
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kernel import VARIABLE, ZC
from parachute_ros.core.model.kinematics import imu_point_body, sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.model.wind import WindOptions, wind_series
from parachute_ros.core.simulation.simulate3d import kernel3d_data

Array = NDArray[np.float64]
INTEGRATORS = ("auto", "rk4", "heun")
#: s, the longest substep ``integrator: auto`` integrates with Heun (2 model evaluations) instead of
#: RK4 (4): up to it Heun's largest local error (spinning at 360 deg/s) stays below a third of the
#: process noise's standard deviation over the substep in every block (24 % at 5 ms, 37 % at 6 ms,
#: 135 % at 10 ms) and moves the estimates of a 60 s 200 Hz drop by 2 % of their sigma
#: (docs/estimator3d.md, "Integrator"). 5.5 ms is half the default max_step_s: a 200 Hz IMU (5 ms,
#: stamps rounded to ~1e-7 s) stays on Heun, an interval split in two substeps (> 5.5 ms each) on RK4.
HEUN_MAX_STEP_S = 0.0055


#: Model error of a synthetic drop (the truth is the filter's model; the remaining error is the
#: turbulence, the IMU's scale factors and the apparent mass held over an IMU interval): the
#: values of the Monte Carlo NEES study of docs/estimator3d.md "Figures" (rad/s^2/sqrt(Hz),
#: m/s^2/sqrt(Hz)); ``estimate3d --config '{"rate_psd": 0.015, "velocity_psd": 0.02}'``.
SYNTHETIC_MODEL_ERROR: dict[str, float] = {"rate_psd": 0.015, "velocity_psd": 0.02}


@dataclass(frozen=True, kw_only=True)
class Config3D:
    alpha: float = 1.0  # sigma-point spread (lambda = alpha^2 (n + kappa) - n)
    beta: float = 2.0
    kappa: float = 0.0
    integrator: str = "auto"  # auto (Heun for substeps <= HEUN_MAX_STEP_S, else RK4) | rk4 | heun
    max_step_s: float = 0.011  # s, largest substep
    freeze_apparent_mass: bool = True  # k11, k33 held over an IMU interval (model.py)
    # process noise densities
    attitude_psd: float = 1e-4  # rad/sqrt(s)
    rate_psd: float = 0.1  # rad/s^2/sqrt(Hz), model error of the angular acceleration
    velocity_psd: float = 0.1  # m/s^2/sqrt(Hz), model error + turbulence acceleration
    altitude_psd: float = 0.02  # m/sqrt(s)
    wind_up_std: float = 0.7  # m/s, stationary std of the vertical wind
    wind_tau_s: float = 10.0  # s, its correlation time
    gust_accel_std: float = 2.5  # m/s^2, stationary std of the air's acceleration a_w per axis
    gust_tau_s: float = 0.03  # s, its correlation time
    gyro_bias_rw: float = 2e-4  # rad/s/sqrt(s)
    accel_bias_rw: float = 2e-3  # m/s^2/sqrt(s)
    baro_bias_rw: float = 0.5  # Pa/sqrt(s), random walk of b_p (baro_bias_tau_s = 0)
    baro_bias_tau_s: float = 0.0  # s, > 0: b_p first-order Gauss-Markov (the port error), std baro_bias_std
    accel_model_std: float = 0.03  # m/s^2 per axis, added to the accelerometer variance
    # initial standard deviations
    tilt_std: float = 0.15  # rad, about the two horizontal axes
    yaw_std: float = 0.6  # rad (heading is unobservable without a heading sensor)
    rate_std: float = 0.1  # rad/s
    velocity_std: float = 2.0  # m/s
    gyro_bias_std: float = 0.01  # rad/s
    accel_bias_std: float = 0.2  # m/s^2
    baro_bias_std: float = 150.0  # Pa (the MS5611 accuracy +-1.5 mbar as 1 sigma); the GM's stationary std
    gate_probability: float = 0.0  # NIS gate (0: none)
    floor: float = 1e-12  # eigenvalue clipping floor (relative)

    def validate(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"estimator3d.integrator: expected one of {', '.join(INTEGRATORS)}, "
                              f"got {self.integrator!r}")
        for name in ("alpha", "max_step_s", "wind_tau_s", "gust_accel_std", "gust_tau_s", "tilt_std", "yaw_std",
                     "rate_std",
                     "velocity_std", "gyro_bias_std", "accel_bias_std", "baro_bias_std"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0.0:
                raise ConfigError(f"estimator3d.{name}: must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.baro_bias_tau_s) and self.baro_bias_tau_s >= 0.0):
            raise ConfigError(f"estimator3d.baro_bias_tau_s: must be a finite number >= 0 (0: random walk), "
                              f"got {self.baro_bias_tau_s!r}")
        if not 0.0 <= self.gate_probability < 1.0:
            raise ConfigError(f"estimator3d.gate_probability: must be in [0, 1), got {self.gate_probability!r}")

    def process_noise(self, dt: float) -> Array:
        """Q (N_E x N_E) over an interval dt (s)."""
        q = np.zeros(N_E)
        q[0:3] = self.attitude_psd**2
        q[IW - 1:IW + 2] = self.rate_psd**2
        q[IV - 1:IV + 2] = self.velocity_psd**2
        q[IH - 1] = self.altitude_psd**2
        q[IWUP - 1] = 2.0 * self.wind_up_std**2 / self.wind_tau_s
        q[IAW - 1:IAW + 2] = 2.0 * self.gust_accel_std**2 / self.gust_tau_s
        q[IBG - 1:IBG + 2] = self.gyro_bias_rw**2
        q[IBA - 1:IBA + 2] = self.accel_bias_rw**2
        q[IBP - 1] = (2.0 * self.baro_bias_std**2 / self.baro_bias_tau_s if self.baro_bias_tau_s > 0.0
                      else self.baro_bias_rw**2)
        return np.diag(q * dt)


def filter_model(system: System, cfg: Config3D) -> FilterModel:
    """The compiled filter model of ``system`` (zero wind, IMU point and mounting of the system)."""
    cfg.validate()
    k = kernel3d_data(system, wind_series(WindOptions(), duration_s=1.0, airspeed_mps=1.0))
    h, _, lp = atmosphere._grid()
    prm = np.zeros(N_MPRM)
    prm[P_TAU_W] = cfg.wind_tau_s
    prm[P_TAU_A] = cfg.gust_tau_s
    prm[P_TAU_P] = cfg.baro_bias_tau_s
    prm[P_MAX_STEP] = cfg.max_step_s
    prm[P_HEUN_MAX_H] = {"auto": HEUN_MAX_STEP_S, "rk4": 0.0, "heun": math.inf}[cfg.integrator]
    prm[P_H_MIN], prm[P_H_MAX] = float(h[0]) + 1.0, float(h[-1]) - 1.0
    prm[P_FREEZE] = 1.0 if cfg.freeze_apparent_mass else 0.0
    prm[P_VARIABLE] = k.d.prm[VARIABLE]
    return FilterModel(k, np.ascontiguousarray(imu_point_body(system), dtype=float),
                       np.ascontiguousarray(sensor_from_body(system), dtype=float),
                       np.ascontiguousarray(h), np.ascontiguousarray(lp), prm)


def canopy_offset(m: FilterModel) -> float:
    """z_c (m): the canopy reference point on the axis, from O."""
    return float(m.k.d.prm[ZC])
