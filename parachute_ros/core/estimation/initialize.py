"""Initial state and covariance from the first samples (steady-descent assumption; the
"Initialisation" section of msg_docs/estimator.md).

At the first barometer sample the system is taken to descend steadily and vertically at the
model's terminal speed V0 = sqrt(2 m g / (rho A CT(0))) at that altitude, with the gyro's pitch
rate. The tilt is the one on a 0.25 deg grid over +-60 deg whose model specific force (vertical
velocity V0, the gyro's q) is closest to the measured one: the direction of the specific force,
atan2(f_x, -f_z), equals the tilt only when nothing accelerates, and right after release the
pendulum acceleration at the store makes it wrong by tens of degrees.

The covariance is J D J^T over independent error sources (tilt, velocity direction, speed, drag
scale, barometer bias and noise, gyro bias and noise, accelerometer biases, disturbances,
apparent masses, vertical wind), so the correlations (u with theta, w with the drag scale, altitude with the
baro bias, q with the gyro bias) are in P0 from the start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import System

# Prior standard deviations that no documented case tunes:
# wide enough for any canopy-store system, narrow enough that the first samples decide.
SPEED_STD_FRACTION = 0.15  # initial speed, fraction of the steady V0 (release transients)
BARO_BIAS_STD_PA = 200.0  # barometer offset, Pa (about 17 m: weather and calibration)
ACCEL_BIAS_STD_MPS2 = 0.2  # accelerometer turn-on bias per axis, m/s^2 (consumer MEMS: 20-60 mg)
APPARENT_MASS_STD = 0.3  # log_k11, log_k33: a factor 1.35 either way (the paper's k scatter)
Q_STD_RPS = 0.05  # pitch rate when no gyro sample is at hand, rad/s

Array = NDArray[np.float64]


@dataclass(frozen=True)
class InitialData:
    pressure_pa: float | None  # first baro sample (None in imu_only)
    pressure_var: float  # Pa^2
    accel_body: Array | None  # (f_x, f_z) of the latest IMU sample, body axes, m/s^2
    gyro_body: float | None  # pitch rate of the latest IMU sample, rad/s
    gyro_var: float  # rad^2/s^2


AccelModel = Callable[[Array], Array]  # states (N, n) -> predicted (f_x, f_z) (N, 2)
TILT_GRID = np.radians(np.arange(-60.0, 60.0 + 1e-9, 0.25))


def _steady(layout: StateLayout, h: float, v0: float, q0: float, theta: Array, z_c: float) -> Array:
    """Steady vertical descents at V0 = ``v0`` (m/s), one per tilt of ``theta`` (rad); the Pade
    lag states at the canopy velocity they lag (u + q z_c, w; ``z_c`` m), their rates 0."""
    x = np.zeros((theta.size, layout.n))
    x[:, layout.altitude] = h
    x[:, layout.theta] = theta
    x[:, layout.u] = -v0 * np.sin(theta)
    x[:, layout.w] = v0 * np.cos(theta)
    x[:, layout.q] = q0
    i_lag = layout.optional("lag_uc")
    if i_lag is not None:
        x[:, i_lag] = x[:, layout.u] + q0 * z_c
        x[:, i_lag + 1] = x[:, layout.w]
    return x


def initial_tilt(layout: StateLayout, h: float, v0: float, q0: float, f_body: Array,
                 accel_model: AccelModel, *, z_c: float = 0.0) -> float:
    """Tilt (rad) whose model specific force in steady vertical descent best matches f_body
    (``z_c``: canopy reference point on the body z axis, m, for the lag states)."""
    f = accel_model(_steady(layout, h, v0, q0, TILT_GRID, z_c))
    cost = np.sum((f - f_body[None, :]) ** 2, axis=1)
    cost = np.where(np.isfinite(cost), cost, np.inf)
    return float(TILT_GRID[int(np.argmin(cost))])


def initial_state(system: System, layout: StateLayout, cfg: EstimatorConfig, data: InitialData,
                  imu_point: Array, z_c: float, accel_model: AccelModel | None = None, *,
                  disturbance_std: tuple[float, float, float],
                  ) -> tuple[Array, Array]:
    """State and covariance after initialisation; ``disturbance_std``: the stationary std of
    (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2) (``DescentEstimator.disturbance_std``)."""
    xp, zp = float(imu_point[0]), float(imu_point[2])
    g = system.gravity_mps2
    theta = 0.0 if data.accel_body is None else math.atan2(float(data.accel_body[0]),
                                                            -float(data.accel_body[1]))
    h = cfg.initial.altitude_m
    q0 = data.gyro_body if data.gyro_body is not None else 0.0
    for _ in range(2):  # the tilt moves the baro point; the altitude sets V0
        if data.pressure_pa is not None:
            p = float(np.clip(data.pressure_pa, *_pressure_range()))
            h_baro = float(atmosphere.altitude_from_pressure(p))
            h = h_baro - xp * math.sin(theta) + zp * math.cos(theta)
        h_eval = float(np.clip(h, atmosphere.H_MIN_M, atmosphere.H_MAX_M))
        v0 = system.derived(altitude_m=h_eval).V0
        if data.accel_body is not None and accel_model is not None:
            theta = initial_tilt(layout, h, v0, q0, np.asarray(data.accel_body), accel_model,
                                 z_c=z_c)
    rho_g = float(atmosphere.density_clamped(h_eval)) * g
    x = _steady(layout, h, v0, q0, np.array([theta]), z_c)[0]

    # independent error sources (columns of J) with their standard deviations
    sources = ["theta", "flight_path", "speed", "drag", "baro_bias", "baro_noise", "altitude",
               "gyro_bias", "gyro_scale", "gyro_noise", "q", "accel_bias_x", "accel_bias_z",
               "dist_u", "dist_w", "dist_q", "log_k11", "log_k33", "wind_up"]
    col = {name: k for k, name in enumerate(sources)}
    sd = np.zeros(len(sources))
    sd[col["theta"]] = math.radians(cfg.initial.theta_std_deg)
    sd[col["flight_path"]] = math.radians(cfg.initial.flight_path_std_deg)
    sd[col["speed"]] = SPEED_STD_FRACTION * v0
    if layout.has("log_drag_scale"):
        sd[col["drag"]] = cfg.initial.drag_scale_std
    if data.pressure_pa is None:
        sd[col["altitude"]] = cfg.initial.altitude_std_m
    else:
        sd[col["baro_noise"]] = math.sqrt(data.pressure_var)
        if layout.has("baro_bias"):
            sd[col["baro_bias"]] = BARO_BIAS_STD_PA
    if layout.has("gyro_bias"):
        sd[col["gyro_bias"]] = cfg.initial.gyro_bias_std
        sd[col["accel_bias_x"]] = sd[col["accel_bias_z"]] = ACCEL_BIAS_STD_MPS2
    if layout.has("gyro_scale"):
        sd[col["gyro_scale"]] = cfg.gyro.scale_error_std
    if layout.has("dist_u"):
        for axis, std in zip(("u", "w", "q"), disturbance_std, strict=True):  # stationary std
            sd[col[f"dist_{axis}"]] = std
    if layout.has("log_k11"):
        sd[col["log_k11"]] = sd[col["log_k33"]] = APPARENT_MASS_STD
    if layout.has("wind_up"):  # its stationary std: the air's motion is unknown at every start
        sd[col["wind_up"]] = cfg.wind.up_std
    if data.gyro_body is not None:
        sd[col["gyro_noise"]] = math.sqrt(data.gyro_var)
    else:
        sd[col["q"]] = Q_STD_RPS

    J = np.zeros((layout.n, len(sources)))
    s, c = math.sin(theta), math.cos(theta)
    # speed error dV = V0 eps - (V0/2) d(log s): a larger drag scale means a slower descent
    dv = {"speed": 1.0, "drag": -0.5 * v0}
    J[layout.theta, col["theta"]] = 1.0
    J[layout.u, col["theta"]] = -v0 * c
    J[layout.w, col["theta"]] = -v0 * s
    # velocity turned by gamma from the vertical: u = -V0 sin(theta - gamma), w = V0 cos(...)
    J[layout.u, col["flight_path"]] = v0 * c
    J[layout.w, col["flight_path"]] = v0 * s
    for src, k in dv.items():
        J[layout.u, col[src]] = -s * k
        J[layout.w, col[src]] = c * k
    # true altitude = h_ISA(p - bias - noise) ~ h + (bias + noise) / (rho g)
    J[layout.altitude, col["baro_bias"]] = 1.0 / rho_g
    J[layout.altitude, col["baro_noise"]] = 1.0 / rho_g
    J[layout.altitude, col["altitude"]] = 1.0
    # true q = gyro - bias - noise
    J[layout.q, col["gyro_bias"]] = -1.0
    J[layout.q, col["gyro_noise"]] = -1.0
    J[layout.q, col["q"]] = 1.0
    J[layout.q, col["gyro_scale"]] = -q0  # gyro = (1 + s) q + b: q ~ gyro - b - s gyro
    for name, src in (("gyro_bias", "gyro_bias"), ("gyro_scale", "gyro_scale"),
                      ("accel_bias_x", "accel_bias_x"),
                      ("accel_bias_z", "accel_bias_z"), ("baro_bias", "baro_bias"),
                      ("log_drag_scale", "drag"), ("dist_u", "dist_u"), ("dist_w", "dist_w"),
                      ("dist_q", "dist_q"), ("log_k11", "log_k11"), ("log_k33", "log_k33"),
                      ("wind_up", "wind_up")):
        i = layout.optional(name)
        if i is not None:
            J[i, col[src]] = 1.0
            if name == "log_drag_scale":
                x[i] = 0.0
    i_lag = layout.optional("lag_uc")
    if i_lag is not None:  # steady (_steady): fully correlated with the velocity they lag
        J[i_lag] = J[layout.u] + z_c * J[layout.q]
        J[i_lag + 1] = J[layout.w]
    # the rates of a second-order lag (lag_uc_rate, lag_w_rate) start at 0 (_steady), with only
    # the floor below as their variance: the steady descent assumed here has none
    P = (J * sd**2) @ J.T
    # a tiny floor keeps P positive definite where sources are exactly shared
    P += np.eye(layout.n) * 1e-10
    return x, P


def _pressure_range() -> tuple[float, float]:
    return (float(atmosphere.pressure(atmosphere.H_MAX_M)),
            float(atmosphere.pressure(atmosphere.H_MIN_M)))
