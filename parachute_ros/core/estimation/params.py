"""The estimator's parameters: one table, as nested frozen dataclasses (name, type, default,
range or choices, description with the unit).

Each section is a dataclass whose fields are the parameters (``Gating.probability``); the dotted
name of a field (``gating.probability``) is its ROS 2 parameter of the ``descent_estimator``
node and its key in ``config/estimator.yaml``. :data:`SPECS` lists them flat, in table order, for
the node's declarations and the documentation; :mod:`.config` validates values against it and
builds the typed :class:`.config.EstimatorConfig` the code reads (``cfg.gating.probability``).
Process-noise terms are white-noise spectral densities given as a standard deviation per square
root of time: over a prediction of length dt the state receives the variance ``value**2 * dt``.
Angles are in radians unless the name ends in ``_deg``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypeVar, cast

ParamValue = bool | int | float | str
T = TypeVar("T", bool, int, float, str)


class ParameterSpec(NamedTuple):
    name: str
    default: ParamValue
    description: str
    constraint: tuple[float, float] | tuple[str, ...]  # (min, max) for numbers, choices for str


MODES = ("imu_baro", "baro_only", "imu_only")
APPARENT_MASS = ("paper", "potential_flow", "constant", "system")
TIME_LAG = ("ignore", "pade")
INTEGRATORS = ("rk4", "heun")
BUDGETS = ("motion", "fixed")
CALIBRATE = ("raise", "replace", "off")
FLAG = (0.0, 1.0)  # booleans carry a dummy numeric range


def param(default: T, constraint: tuple[float, float] | tuple[str, ...], description: str) -> T:
    """A parameter: a dataclass field with its default, range (or choices) and description."""
    out: T = field(default=default, metadata={"constraint": constraint,
                                              "description": description})
    return out


@dataclass(frozen=True)
class Model:
    """The filter's process model: apparent mass, time lag, integrator, augmented states."""

    apparent_mass: str = param('paper', APPARENT_MASS,
        "apparent mass used by the filter: paper (constant k11=1.3, k33=2.0, Yavuz Fig. 4), "
        "potential_flow (k11=0.81, k33=2.14), constant (model.k11, model.k33) or system (as "
        "in the system file, variable tables iterate per sigma point)")
    k11: float = param(1.3, (0.0, 20.0),
        "k11 with model.apparent_mass = constant")
    k33: float = param(2.0, (0.0, 20.0),
        "k33 with model.apparent_mass = constant")
    time_lag: str = param('ignore', TIME_LAG,
        "Polpitye time lag of the system file: ignore (filter uses tau = 0) or pade "
        "(Pade states for the lagged canopy velocity, of order model.pade_order; only when the "
        "system has tau > 0)")
    pade_order: int = param(1, (1.0, 2.0),
        "order of the Pade approximation of the lag with model.time_lag = pade: 1 (states lag_uc, "
        "lag_w; phase -2 atan(w tau / 2), 2.8 % short of the delay's -w tau at w tau = 0.6) or 2 "
        "(also lag_uc_rate, lag_w_rate; 0.03 % short at w tau = 0.6)")
    max_step_s: float = param(0.01, (0.0001, 0.2),
        "largest substep of the prediction, s")
    integrator: str = param('rk4', INTEGRATORS,
        "integrator of the prediction: rk4 (classical, 4 model evaluations per substep) or "
        "heun (2nd order, 2 evaluations: half the prediction cost; see docs/performance.md "
        "for the difference it makes)")
    estimate_drag_scale: bool = param(True, FLAG,
        "estimate a multiplicative scale on the canopy force (state log_drag_scale) to absorb "
        "a wrong drag area")
    disturbance_states: bool = param(True, FLAG,
        "model-error accelerations dist_u, dist_w, dist_q as Gauss-Markov states, in the "
        "prediction and the accelerometer model")
    estimate_apparent_mass: bool = param(True, FLAG,
        "estimate ln(k11/k11_config) and ln(k33/k33_config) as random-walk states "
        "(constant-coefficient model with learned coefficients)")
    consider_gyro_scale: bool = param(True, FLAG,
        "carry the gyro scale-factor error as a consider (Schmidt) state gyro_scale: std "
        "gyro.scale_error_std, never updated, so its correlation over time enters the "
        "covariance without the state soaking up model error; replaces the per-sample "
        "scale-error variance")
    vertical_wind: bool = param(True, FLAG,
        "estimate the vertical wind wind_up (m/s, up) as a first-order Gauss-Markov state "
        "(wind.up_std, wind.tau_s): the air's vertical motion moves the store's inertial descent "
        "rate (what the barometer sees) on 10 s scales while drag holds its speed relative to "
        "the air at the model's trim")


@dataclass(frozen=True)
class Initial:
    """Initialisation (steady descent at V0): the prior standard deviations."""

    altitude_m: float = param(1000.0, (-1000.0, 32000.0),
        "altitude used in imu_only mode, m MSL")
    altitude_std_m: float = param(200.0, (0.1, 10000.0),
        "its standard deviation (imu_only), m")
    theta_std_deg: float = param(10.0, (0.1, 90.0),
        "pitch std after initialisation (accelerometer tilt, or 0 without IMU): covers the "
        "angle of attack at release")
    flight_path_std_deg: float = param(10.0, (0.0, 90.0),
        "std of the initial velocity direction of O from the vertical (the steady-descent "
        "assumption holds it at 0): covers a start in a swinging descent")
    gyro_bias_std: float = param(0.01, (1e-06, 1.0),
        "initial gyro bias std, rad/s")
    drag_scale_std: float = param(0.1, (0.0001, 2.0),
        "initial std of log_drag_scale")


@dataclass(frozen=True)
class ProcessNoise:
    """Random walks of the states: std per sqrt(s), variance value**2 * dt per prediction."""

    altitude: float = param(0.02, (0.0, 100.0),
        "altitude rate noise, m/s/sqrt(Hz)")
    gyro_bias: float = param(2e-05, (0.0, 1.0),
        "gyro bias random walk, rad/s/sqrt(s); the bias_random_walk of the ICM-42688-P "
        "profile (config/sensors/icm42688p.yaml; assumed there, the data sheet gives no bias "
        "instability)")
    accel_bias: float = param(0.0001, (0.0, 10.0),
        "accelerometer bias random walk (body x and z), m/s^2/sqrt(s); the bias_random_walk "
        "of the ICM-42688-P profile (config/sensors/icm42688p.yaml; assumed there)")
    drag_scale: float = param(0.005, (0.0, 1.0),
        "random walk of log_drag_scale, 1/sqrt(s)")


@dataclass(frozen=True)
class Disturbance:
    """The model-error accelerations dist_u, dist_w, dist_q (Gauss-Markov states)."""

    budget: str = param('motion', BUDGETS,
        "stationary std of dist_u, dist_w, dist_q: motion (disturbance.u_std, w_std, q_std as "
        "floors and, in quadrature, the rms change of the model's accelerations when k11 or "
        "k33 changes by disturbance.motion_variation, along the filter model's own descent "
        "released at disturbance.reference_pitch_deg; core/estimation/budget.py) or fixed (the "
        "three values themselves; raise them to 0.15, 0.05, 0.05 for a fixed budget sized for "
        "the hemispherical)")
    motion_variation: float = param(0.0225, (0.0, 5.0),
        "relative change of k11 / k33 whose effect on the accelerations along the reference "
        "descent sizes the budget; 0.0225: the hemispherical model error along the true paths "
        "(0.23, 0.055 m/s^2, 0.057 rad/s^2 rms) against the sensitivity there "
        "(msg_docs/estimator.md)")
    reference_pitch_deg: float = param(10.0, (-89.0, 89.0),
        "release tilt of the reference descent, deg")
    u_std: float = param(0.002, (0.0, 100.0),
        "stationary std of dist_u (the floor with disturbance.budget motion: model error the "
        "apparent mass does not explain; about the cruciform 4:1's own u' error along its "
        "truth, 0.003 with the motion term; sized for calm air: raise it in turbulence), "
        "m/s^2")
    w_std: float = param(0.0005, (0.0, 100.0),
        "stationary std of dist_w (the floor with disturbance.budget motion; the cruciform "
        "4:1's own w' error 0.0002, rounded up), m/s^2")
    q_std: float = param(0.002, (0.0, 100.0),
        "stationary std of dist_q (the floor with disturbance.budget motion; above the "
        "cruciform 4:1's own q' error 0.0004: below 0.002 an imu_only filter's descent rate "
        "is overconfident, its speed being seen through the model's swing only), rad/s^2")


@dataclass(frozen=True)
class Wind:
    """The vertical wind wind_up (model.vertical_wind): first-order Gauss-Markov."""

    up_std: float = param(0.7, (0.0, 20.0),
        "stationary std of wind_up, also its initial std at every (re)initialisation, m/s "
        "(the 3-D filter's wind_up_std)")
    tau_s: float = param(10.0, (0.1, 10000.0),
        "correlation time of wind_up, s (the 3-D filter's wind_tau_s)")


@dataclass(frozen=True)
class Accel:
    """The accelerometer (body x and z specific force)."""

    noise_std: float = param(0.05, (1e-06, 100.0),
        "accelerometer noise per sample when the message gives no covariance, m/s^2")
    saturation_mps2: float = param(0.0, (0.0, 1e5),
        "an IMU sample with an accelerometer axis at or beyond this magnitude is refused "
        "(saturated: the sensor clipped); 0: off (parachute-ros calibrate finds the limit from "
        "the log's flat tops), m/s^2")


@dataclass(frozen=True)
class Gyro:
    """The gyro (pitch axis)."""

    noise_std: float = param(0.003, (1e-07, 10.0),
        "gyro noise per sample when the message gives no covariance, rad/s")
    scale_error_std: float = param(0.005, (0.0, 0.5),
        "gyro scale-factor error (fraction): adds (value * measured pitch rate)^2 to the gyro "
        "variance; 0.005 = the +-0.5 % tolerance of consumer MEMS gyros (ICM-42688-P data "
        "sheet)")
    saturation_rps: float = param(0.0, (0.0, 1e4),
        "an IMU sample with a gyro axis at or beyond this magnitude is refused (saturated: "
        "pinned at the range); 0: off, rad/s")


@dataclass(frozen=True)
class Baro:
    """The barometer (static pressure)."""

    noise_std: float = param(3.0, (0.001, 10000.0),
        "barometer noise per sample when the message gives no (or zero) variance, Pa")
    spike_pa: float = param(500.0, (0.0, 1e6),
        "a barometer sample further than this from the median of the last 0.5 s "
        "of samples is refused (pressure_spike: an ejection charge in the bay, a deployment "
        "shock; core/sensors/spikes.py); 0: off, Pa")


@dataclass(frozen=True)
class Still:
    """The still (not yet released) state (core/sensors/still_monitor.py)."""

    enabled: bool = param(True, FLAG,
        "recognise a store that does not move (specific force about g, no rotation, constant "
        "pressure over 2 s; the criteria: core/sensors/still_monitor.py): report it as mode still "
        "with zero velocity instead of a descent, start the descent filter at the release; off "
        "without a barometer (imu_only)")
    calibrate: str = param("raise", CALIBRATE,
        "at the release take the per-sample noise of the fused sensors from the still stretch "
        "(its last 60 s, at least 5 s; Allan deviation, core/sensors/still_record.py) for "
        "accel.noise_std, gyro.noise_std, baro.noise_std: raise (only where it is larger than "
        "the configured value, which stays the floor: in flight, flow and vibration add to the "
        "sensor's own noise; on two real subscale flights the pad's 0.85-1.1 Pa in place of 3 Pa "
        "cut the barometer's NIS in band 0.34-0.55 to 0.13-0.19 under the main), replace, or "
        "off; never those the user gave (a value other than the default at start, or set at "
        "runtime) nor those the messages carry a covariance for; reported in "
        "health()['calibration'] and /diagnostics")


@dataclass(frozen=True)
class Gating:
    """The NIS gate of each measurement."""

    enabled: bool = param(True, FLAG,
        "reject measurements whose NIS exceeds the chi-square quantile")
    probability: float = param(0.9999, (0.5, 0.999999999999),
        "chi-square quantile of the gate (per measurement dimension)")
    max_consecutive_rejections: int = param(200, (1.0, 1000000000.0),
        "reset after this many gated samples of one sensor in a row")


@dataclass(frozen=True)
class Health:
    """The NIS statistics of the health report."""

    nis_window: int = param(1000, (1.0, 10000000.0),
        "length of the NIS ring buffer per sensor")
    band_probability: float = param(0.95, (0.5, 0.9999),
        "two-sided chi-square band for the NIS fraction-in-band statistic")


@dataclass(frozen=True)
class Limits:
    """Sample checks and state limits."""

    min_pressure_pa: float = param(1000.0, (868.1, 1000000.0),
        "lower pressure is rejected, Pa")
    max_pressure_pa: float = param(113000.0, (868.1, 113900.0),
        "higher pressure is rejected, Pa")
    max_gap_s: float = param(2.0, (0.01, 3600.0),
        "a larger gap between stamps resets the filter, s")


@dataclass(frozen=True)
class Parameters:
    """Every estimator parameter, by section."""

    mode: str = param("imu_baro", MODES,
        "sensors fused: imu_baro, baro_only (no IMU states), imu_only (no baro-bias state; "
        "altitude from initial.altitude_m)")
    model: Model = field(default_factory=Model)
    initial: Initial = field(default_factory=Initial)
    process_noise: ProcessNoise = field(default_factory=ProcessNoise)
    disturbance: Disturbance = field(default_factory=Disturbance)
    wind: Wind = field(default_factory=Wind)
    accel: Accel = field(default_factory=Accel)
    gyro: Gyro = field(default_factory=Gyro)
    baro: Baro = field(default_factory=Baro)
    still: Still = field(default_factory=Still)
    gating: Gating = field(default_factory=Gating)
    health: Health = field(default_factory=Health)
    limits: Limits = field(default_factory=Limits)


SECTIONS: dict[str, type[Any]] = {f.name: f.type if isinstance(f.type, type) else globals()[f.type]
                                  for f in dataclasses.fields(Parameters) if f.name != "mode"}


def _specs() -> tuple[ParameterSpec, ...]:
    out = []
    for f in dataclasses.fields(Parameters):
        fields = [(f.name, f)] if f.name == "mode" else [
            (f"{f.name}.{g.name}", g) for g in dataclasses.fields(SECTIONS[f.name])]
        out += [ParameterSpec(name, cast(ParamValue, g.default), g.metadata["description"],
                              g.metadata["constraint"]) for name, g in fields]
    return tuple(out)


SPECS: tuple[ParameterSpec, ...] = _specs()
SPEC_BY_NAME: dict[str, ParameterSpec] = {s.name: s for s in SPECS}
