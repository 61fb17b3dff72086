"""Process noise of the filter: the random walks of :class:`ProcessNoise` and the stationary std
of the model-error states dist_u, dist_w, dist_q from the system's own motion (the budget).

Q per second, diagonal, does not depend on the state. The dist states are first-order
Gauss-Markov processes with correlation time :data:`DISTURBANCE_TAU_S` and stationary std sigma,
so their white driving density is sigma sqrt(2 / tau_d); so is the vertical wind ``wind_up``'s
(``wind.up_std``, ``wind.tau_s``). The kinematic states (altitude aside)
get no noise of their own: theta' = q is exact in the pitch-plane model and the model error of
u', w', q' is carried by the dist states.

The filter's constant apparent-mass model is wrong in proportion to the motion: the apparent
masses multiply the accelerations and, through the Munk moment (a33 - a11) u w, the angle of
attack. A canopy that keeps oscillating (the hemispherical, statically unstable at alpha = 0)
has a large model error, one whose oscillation dies out (the cruciform 4:1) a small one, so one
fixed budget cannot serve both. ``disturbance.budget: motion`` (the default; ``fixed`` uses the
floors alone) sizes the budget per system, before any data:

    std_i = hypot(floor_i, S_i),   S_i = rms over REFERENCE_WINDOW_S of |change of a_i|

where ``change of a_i`` is the change of the model's acceleration i (u', w', q') when the filter's
k11 or k33 changes by the fraction ``disturbance.motion_variation`` (the two changes in
quadrature), along a descent of the filter's own model (its constant coefficients, no time lag
unless the filter models it) released at ``disturbance.reference_pitch_deg`` from
:data:`REFERENCE_ALTITUDE_M`. The floors ``disturbance.{u,w,q}_std`` cover what the reference
motion does not (gusts, a stable canopy disturbed). With ``model.apparent_mass: system`` the
filter's coefficients are not constants and S = 0.

A reference descent that tumbles (|theta| reaches 90 deg, or the state overflows) is used up to
that point. It is integrated here with the NumPy model (RK4, fixed step), not the compiled
kernel, so that building an estimator never triggers a numba compilation (the node builds one
before it spins); cached per process.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from dataclasses import replace
from typing import cast

import numpy as np

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import ConstantApparentMass
from parachute_ros.core.model.dynamics import Accelerations, ModelParams, accelerations, kinematics
from parachute_ros.core.model.system import System

DISTURBANCE_TAU_S = 0.05  # correlation time of dist_u, dist_w, dist_q, s: shorter than the pitch
# period (1-3 s) so the states absorb model error without becoming a second slow dynamics
REFERENCE_ALTITUDE_M = 1000.0  # release altitude of the reference descent of the budget, m MSL
BARO_BIAS_WALK = 0.5  # barometer offset random walk, Pa/sqrt(s) (weather drift over a descent)
APPARENT_MASS_WALK = 0.01  # log_k11, log_k33 random walk, 1/sqrt(s): slow learning of the coefficients

Array = np.ndarray

REFERENCE_WINDOW_S = (5.0, 30.0)  # s after release: past the release transient, a few periods
REFERENCE_STEP_S = 0.02  # s, RK4 step of the reference descent (periods are 2-4 s)

_CACHE: dict[str, tuple[float, float, float]] = {}


def reference_sensitivity(params: ModelParams, *, tau_s: float, variation: float,
                          pitch_deg: float, altitude_m: float, speed_mps: float,
                          pade_order: int = 1) -> tuple[float, float, float]:
    """S = (S_u m/s^2, S_w m/s^2, S_q rad/s^2): rms sensitivity of the model's accelerations to
    a change of k11 / k33 by the fraction ``variation`` along its own descent (module doc).

    ``pitch_deg``: axis tilt from the vertical at release, deg; ``altitude_m``: release altitude
    of O, m MSL; ``speed_mps``: vertical descent speed at release, m/s (the system's V0 there);
    ``tau_s``: Pade time lag of the filter's model, s (0: none), of order ``pade_order`` (1, 2).
    """
    for name, value, lo, hi in (("disturbance.motion_variation", variation, 0.0, 5.0),
                                ("disturbance.reference_pitch_deg", pitch_deg, -89.0, 89.0),
                                ("reference altitude", altitude_m,
                                 atmosphere.H_MIN_M, atmosphere.H_MAX_M)):
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"{name}: must be within [{lo:g}, {hi:g}], got {value!r}")
    if variation == 0.0 or not isinstance(params.am, ConstantApparentMass):
        return (0.0, 0.0, 0.0)
    args = (params, tau_s, variation, pitch_deg, altitude_m, speed_mps, pade_order)
    key = hashlib.sha1(pickle.dumps(args)).hexdigest()
    if key not in _CACHE:
        _CACHE[key] = _compute(*args)
    return _CACHE[key]


def _accelerations(params: ModelParams, tau_s: float, x: Array) -> Accelerations:
    """The model's (u', w', q') at state(s) x = (altitude, theta, u, w, q[, lag_uc, lag_w[,
    lag_uc_rate, lag_w_rate]]) (..., n): density at the canopy point, the lagged canopy velocity
    of the Pade states (2 lag - v; second order, n = 9: v - tau rate; as the filter's kernel)."""
    th, u, w, q = x[..., 1], x[..., 2], x[..., 3], x[..., 4]
    uc = u + q * params.z_c
    aero = (None if tau_s <= 0.0 else (uc - tau_s * x[..., 7], w - tau_s * x[..., 8])
            if x.shape[-1] == 9 else (2.0 * x[..., 5] - uc, 2.0 * x[..., 6] - w))
    rho = atmosphere.density_clamped(x[..., 0] - params.z_c * np.cos(th))
    return accelerations(params, th, u, w, q, x[..., 0], rho=rho, aero_velocity=aero)


def _derivative(params: ModelParams, tau_s: float, x: Array) -> Array:
    acc = _accelerations(params, tau_s, x)
    u, w, q = x[..., 2], x[..., 3], x[..., 4]
    d = np.zeros_like(x)
    d[..., 0] = kinematics(x[..., 1], u, w)[1]
    d[..., 1] = q
    d[..., 2], d[..., 3], d[..., 4] = acc.u_dot, acc.w_dot, acc.q_dot
    if tau_s > 0.0 and x.shape[-1] == 9:  # second order: lag' = rate,
        k = 12.0 / tau_s**2  # rate' = (12 / tau^2) (v - lag - (tau / 2) rate) for v in (u_c, w)
        d[..., 5], d[..., 6] = x[..., 7], x[..., 8]
        d[..., 7] = k * (u + q * params.z_c - x[..., 5] - 0.5 * tau_s * x[..., 7])
        d[..., 8] = k * (w - x[..., 6] - 0.5 * tau_s * x[..., 8])
    elif tau_s > 0.0:  # first order: lag' = (2 / tau) (v - lag) for v in (u_c, w)
        k = 2.0 / tau_s
        d[..., 5] = k * (u + q * params.z_c - x[..., 5])
        d[..., 6] = k * (w - x[..., 6])
    return d


def _rk4(params: ModelParams, tau_s: float, x: Array, h: float) -> Array:
    k1 = _derivative(params, tau_s, x)
    k2 = _derivative(params, tau_s, x + 0.5 * h * k1)
    k3 = _derivative(params, tau_s, x + 0.5 * h * k2)
    k4 = _derivative(params, tau_s, x + h * k3)
    out: Array = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out


def _sensitivity(params: ModelParams, tau_s: float, states: Array, variation: float) -> Array:
    """|change of (u', w', q')| at ``states`` (steps, n) when k11 or k33 changes by the fraction
    ``variation``, the two in quadrature: (3 axes, steps)."""
    am = params.am
    assert isinstance(am, ConstantApparentMass)
    xs = np.stack([states, states, states])  # (3 variants, steps, n)
    one = 1.0 + variation
    f11 = np.broadcast_to(np.array([1.0, one, 1.0]).reshape(3, 1), xs.shape[:-1])
    f33 = np.broadcast_to(np.array([1.0, 1.0, one]).reshape(3, 1), xs.shape[:-1])
    k11, k33 = np.full(xs.shape[:-1], am.k11) * f11, np.full(xs.shape[:-1], am.k33) * f33
    # ConstantApparentMass broadcasts its coefficients, so arrays work per state
    varied = replace(params, am=replace(am, k11=cast(float, k11), k33=cast(float, k33)))
    acc = _accelerations(varied, tau_s, xs)
    a = np.stack([acc.u_dot, acc.w_dot, acc.q_dot])  # (3 axes, 3 variants, steps)
    out: Array = np.hypot(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    return out


def _compute(params: ModelParams, tau_s: float, variation: float, pitch_deg: float,
             altitude_m: float, speed_mps: float, pade_order: int) -> tuple[float, float, float]:
    # altitude, theta, u, w, q[, lag_uc, lag_w[, lag_uc_rate, lag_w_rate]]
    x = np.zeros(5 if tau_s <= 0.0 else 7 if pade_order == 1 else 9)
    th = math.radians(pitch_deg)  # release as core.simulation.simulate: vertical descent, axis tilted
    x[0], x[1] = altitude_m, th
    x[2], x[3] = -speed_mps * math.sin(th), speed_mps * math.cos(th)
    t0, t1 = REFERENCE_WINDOW_S
    n_skip, n_end = round(t0 / REFERENCE_STEP_S), round(t1 / REFERENCE_STEP_S)
    if tau_s > 0.0:  # lag states start at the current velocity (steady), rates at 0
        x[5], x[6] = x[2] + x[4] * params.z_c, x[3]
    path = [x]
    for _ in range(n_end):
        with np.errstate(all="ignore"):
            x = _rk4(params, tau_s, x, REFERENCE_STEP_S)
        if not (np.all(np.isfinite(x)) and abs(x[1]) < 0.5 * math.pi):
            break  # tumbling (a model unstable beyond its tables): the motion until then
        path.append(x)
    states = np.array(path[n_skip:] if len(path) > n_skip + 1 else path)
    change = _sensitivity(params, tau_s, states, variation)  # (3 axes, steps)
    u, w, q = (float(v) for v in np.sqrt(np.mean(change**2, axis=1)))
    return (u, w, q)


def disturbance_std(floors: tuple[float, float, float], sensitivity: tuple[float, float, float]
                    ) -> tuple[float, float, float]:
    """Stationary std of (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2): floors and S in quadrature."""
    u, w, q = (math.hypot(f, s) for f, s in zip(floors, sensitivity, strict=True))
    return (u, w, q)


class ProcessNoise:
    """Densities per state (unit of the state per sqrt(s)) and the diagonal of Q per second."""

    def __init__(self, cfg: EstimatorConfig, layout: StateLayout, *, system: System,
                 tau_s: float) -> None:
        """``system``: the filter's system (its model parameters and steady descent speed);
        ``tau_s``: Pade lag of the filter's model, s (0: none)."""
        pn = cfg.process_noise
        #: process-noise density by state name (states not listed: none)
        self.densities: dict[str, float] = {
            "altitude": pn.altitude, "gyro_bias": pn.gyro_bias, "accel_bias_x": pn.accel_bias,
            "accel_bias_z": pn.accel_bias, "baro_bias": BARO_BIAS_WALK,
            "log_drag_scale": pn.drag_scale, "log_k11": APPARENT_MASS_WALK,
            "log_k33": APPARENT_MASS_WALK}
        #: stationary std of (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2), see :mod:`.budget`
        self.disturbance_std = _budget(cfg, layout, system, tau_s)
        if layout.has("dist_u"):
            root = math.sqrt(2.0 / DISTURBANCE_TAU_S)  # Gauss-Markov driving density
            for axis, std in zip(("u", "w", "q"), self.disturbance_std, strict=True):
                self.densities[f"dist_{axis}"] = std * root
        if layout.has("wind_up"):  # Gauss-Markov: stationary std wind.up_std, time constant wind.tau_s
            self.densities["wind_up"] = cfg.wind.up_std * math.sqrt(2.0 / cfg.wind.tau_s)
        #: diagonal of Q per second of prediction
        self.qdiag: Array = np.array([self.densities.get(name, 0.0) ** 2 for name in layout.names])


def _budget(cfg: EstimatorConfig, layout: StateLayout, system: System,
            tau_s: float) -> tuple[float, float, float]:
    d = cfg.disturbance
    floors = (d.u_std, d.w_std, d.q_std)
    if not layout.has("dist_u") or d.budget == "fixed":
        return floors
    h = REFERENCE_ALTITUDE_M
    try:
        sens = reference_sensitivity(
            ModelParams.from_system(system), tau_s=tau_s, variation=d.motion_variation,
            pitch_deg=d.reference_pitch_deg, altitude_m=h,
            speed_mps=system.derived(altitude_m=h).V0,
            pade_order=2 if layout.has("lag_uc_rate") else 1)
    except ValueError as err:
        raise ConfigError(f"disturbance.budget: motion: {err}") from err
    return disturbance_std(floors, sens)
