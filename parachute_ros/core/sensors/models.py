"""Sensor error models and sensor profiles (ROS-free).

A *sensor profile* (``config/sensors/<name>.yaml``) pairs an IMU and a barometer. Each section is
given inline or as ``preset: <device file>`` naming another file in ``config/sensors`` (for
example ``icm42688p`` or ``ms5611``); keys next to ``preset`` override the device file.

IMU error model, per axis, separately for the accelerometer (units m/s^2) and the gyro (rad/s)::

    y_k = clip(quantize((1 + s) x_k + b_0 + b_k + n_k), +-range)
    b_k = b_{k-1} + bias_random_walk sqrt(dt) N(0, 1),   b_0 ~ N(0, bias_sigma^2),
    s ~ N(0, scale_factor_sigma^2),   n_k ~ N(0, sigma_w^2),   sigma_w = noise_density sqrt(f_s / 2)

``noise_density`` is the one-sided white-noise spectral density a data sheet quotes (unit/sqrt(Hz));
samples at rate ``f_s`` cover the band [0, f_s / 2], hence ``sigma_w``. Quantization rounds to the
LSB size (0: off); ``range`` is the full scale (0: unlimited). Time stamps carry the host's
stamping jitter: stamp_k = t_k + clip(N(0, rate_jitter_s^2), +-0.4 / f_s) while the sample itself
is taken at t_k (the sensor's own clock is assumed exact).

Barometer: p_k = quantize(lag(p)(t_k) + offset + N(0, noise_pa^2)); ``lag`` is a first-order lag
with time constant ``lag_s`` (the conversion / response time), ``offset = offset_pa +
N(0, offset_sigma_pa^2)`` is drawn once per run.

The variances a driver would publish (``sample_variance``) are the white noise plus the
quantization noise q^2 / 12; biases and scale factors are not part of the per-sample variance.
Random draws come from independent streams derived from one seed, so a change of duration or
rate leaves the drawn biases and scale factors unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.paths import resolve
from parachute_ros.core.validate import Section, read_yaml

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AxisErrors:
    """Error parameters shared by the three axes of one triad (units of the measured quantity)."""

    noise_density: float  # unit/sqrt(Hz), one-sided white-noise density
    bias_sigma: float  # unit, 1-sigma turn-on bias
    bias_random_walk: float  # unit/sqrt(s): bias increment over dt has sigma = value sqrt(dt)
    scale_factor_sigma: float  # dimensionless, 1-sigma sensitivity error
    quantization: float  # unit per LSB, 0 = none
    range: float  # full scale +-range, 0 = unlimited


@dataclass(frozen=True)
class ImuProfile:
    name: str
    datasheet: str
    rate_hz: float  # default sample rate, Hz
    rate_jitter_s: float  # 1-sigma time-stamp jitter, s
    accel: AxisErrors  # m/s^2
    gyro: AxisErrors  # rad/s
    has_orientation: bool  # the device outputs an attitude solution
    orientation_noise_rad: float  # 1-sigma attitude error per axis, rad (if has_orientation)


@dataclass(frozen=True)
class BaroProfile:
    name: str
    datasheet: str
    rate_hz: float  # default sample rate, Hz
    rate_jitter_s: float  # 1-sigma time-stamp jitter, s
    noise_pa: float  # 1-sigma white noise, Pa
    offset_pa: float  # fixed offset, Pa
    offset_sigma_pa: float  # 1-sigma offset drawn per run, Pa
    lag_s: float  # first-order lag time constant, s (0 = none)
    quantization_pa: float  # Pa per LSB, 0 = none


@dataclass(frozen=True)
class SensorProfile:
    name: str
    description: str
    imu: ImuProfile
    baro: BaroProfile


def white_noise_std(noise_density: float, rate_hz: float) -> float:
    """Per-sample white-noise sigma for a one-sided density sampled at ``rate_hz``."""
    return noise_density * math.sqrt(rate_hz / 2.0)


def sample_variance(axis: AxisErrors, rate_hz: float) -> float:
    """Per-sample variance of one axis (white noise + quantization), unit^2."""
    return white_noise_std(axis.noise_density, rate_hz) ** 2 + axis.quantization**2 / 12.0


def baro_variance(baro: BaroProfile) -> float:
    """Per-sample variance of the pressure, Pa^2 (white noise + quantization)."""
    return baro.noise_pa**2 + baro.quantization_pa**2 / 12.0


# ---- loading -------------------------------------------------------------------------------


def _device_data(raw: Any, key: str) -> tuple[dict[str, Any], str]:
    if not isinstance(raw, dict):
        raise ConfigError(f"{key}: expected a mapping or {{preset: name}}, got {raw!r}")
    if "preset" not in raw:
        return raw, key
    preset = raw["preset"]
    if not isinstance(preset, str):
        raise ConfigError(f"{key}.preset: must be a device file name, got {preset!r}")
    base = read_yaml(resolve(preset, "sensors"))
    merged = {k: v for k, v in base.items() if k not in ("kind",)}
    merged.update({k: v for k, v in raw.items() if k != "preset"})
    return merged, key


def _axis(sec: Section) -> AxisErrors:
    out = AxisErrors(
        noise_density=sec.number("noise_density", 0.0, minimum=0.0),
        bias_sigma=sec.number("bias_sigma", 0.0, minimum=0.0),
        bias_random_walk=sec.number("bias_random_walk", 0.0, minimum=0.0),
        scale_factor_sigma=sec.number("scale_factor_sigma", 0.0, minimum=0.0, maximum=0.5),
        quantization=sec.number("quantization", 0.0, minimum=0.0),
        range=sec.number("range", 0.0, minimum=0.0),
    )
    sec.finish()
    return out


def _imu(raw: Any) -> ImuProfile:
    data, key = _device_data(raw, "imu")
    sec = Section(data, key)
    prof = ImuProfile(
        name=sec.string("name", "imu"), datasheet=sec.string("datasheet", "unspecified"),
        rate_hz=sec.number("rate_hz", 400.0, minimum=0.0, exclusive=True),
        rate_jitter_s=sec.number("rate_jitter_s", 0.0, minimum=0.0),
        accel=_axis(sec.section("accel")), gyro=_axis(sec.section("gyro")),
        has_orientation=sec.boolean("has_orientation", False),
        orientation_noise_rad=sec.number("orientation_noise_rad", 0.0, minimum=0.0),
    )
    sec.string("notes", "")
    sec.finish()
    return prof


def _baro(raw: Any) -> BaroProfile:
    data, key = _device_data(raw, "baro")
    sec = Section(data, key)
    prof = BaroProfile(
        name=sec.string("name", "baro"), datasheet=sec.string("datasheet", "unspecified"),
        rate_hz=sec.number("rate_hz", 50.0, minimum=0.0, exclusive=True),
        rate_jitter_s=sec.number("rate_jitter_s", 0.0, minimum=0.0),
        noise_pa=sec.number("noise_pa", 0.0, minimum=0.0),
        offset_pa=sec.number("offset_pa", 0.0),
        offset_sigma_pa=sec.number("offset_sigma_pa", 0.0, minimum=0.0),
        lag_s=sec.number("lag_s", 0.0, minimum=0.0, maximum=10.0),
        quantization_pa=sec.number("quantization_pa", 0.0, minimum=0.0),
    )
    sec.string("notes", "")
    sec.finish()
    return prof


def load_sensor_profile(source: str | Path | dict[str, Any]) -> SensorProfile:
    """Load a sensor profile from a YAML path, a preset name in ``config/sensors`` or a mapping."""
    if isinstance(source, dict):
        data, where = source, "sensor profile"
    else:
        path = resolve(source, "sensors")
        data, where = read_yaml(path), str(path)
    top = Section(data, "")
    kind = top.string("kind", "profile", choices=("profile", "imu", "baro"))
    if kind != "profile":
        raise ConfigError(
            f"{where}: is a device file (kind: {kind}), not a sensor profile; use a profile that names it "
            f"(e.g. 'consumer') or write {{imu: {{preset: ...}}, baro: {{preset: ...}}}}"
        )
    try:
        profile = SensorProfile(
            name=top.string("name", "sensors"), description=top.string("description", ""),
            imu=_imu(top.raw("imu")), baro=_baro(top.raw("baro")),
        )
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    top.raw("calibration", None)  # what `parachute-ros calibrate` found (core/sensors/calibration_file.py)
    top.finish()
    return profile


# ---- simulation of the errors --------------------------------------------------------------


@dataclass(frozen=True)
class ImuMeasurements:
    stamps_s: Array  # (N,) time stamps incl. jitter, s (same clock as the input times)
    accel: Array  # (N, 3) measured specific force, m/s^2, sensor frame
    gyro: Array  # (N, 3) measured angular rate, rad/s, sensor frame
    accel_variance: float  # per-sample variance, (m/s^2)^2
    gyro_variance: float  # per-sample variance, (rad/s)^2
    accel_bias: Array  # (N, 3) total bias (turn-on + random walk), m/s^2
    gyro_bias: Array  # (N, 3) rad/s
    accel_scale: Array  # (3,) scale-factor errors
    gyro_scale: Array  # (3,)


@dataclass(frozen=True)
class BaroMeasurements:
    stamps_s: Array  # (M,) s
    pressure_pa: Array  # (M,) Pa
    variance_pa2: float
    offset_pa: float  # drawn offset of this run, Pa


def _streams(seed: int, n: int) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def _triad(x: Array, axis: AxisErrors, dt: float, rate_hz: float,
           rngs: list[np.random.Generator]) -> tuple[Array, Array, Array]:
    n = x.shape[0]
    scale = rngs[0].normal(0.0, 1.0, 3) * axis.scale_factor_sigma
    bias0 = rngs[1].normal(0.0, 1.0, 3) * axis.bias_sigma
    steps = rngs[2].normal(0.0, 1.0, (n, 3)) * (axis.bias_random_walk * math.sqrt(dt))
    steps[0] = 0.0
    bias = bias0 + np.cumsum(steps, axis=0)
    y = (1.0 + scale) * x + bias + rngs[3].normal(0.0, 1.0, (n, 3)) * white_noise_std(
        axis.noise_density, rate_hz)
    if axis.quantization > 0.0:
        y = np.round(y / axis.quantization) * axis.quantization
    if axis.range > 0.0:
        y = np.clip(y, -axis.range, axis.range)
    return y, bias, scale


def _jitter(t: Array, sigma: float, period: float, rng: np.random.Generator) -> Array:
    if sigma <= 0.0:
        return t.copy()
    return t + np.clip(rng.normal(0.0, sigma, t.shape), -0.4 * period, 0.4 * period)


def simulate_imu(t_s: Array, accel_true: Array, gyro_true: Array, profile: ImuProfile, *,
                 rate_hz: float, seed: int) -> ImuMeasurements:
    """Apply the IMU error model to true samples on the uniform grid ``t_s`` (spacing 1/rate)."""
    t = np.asarray(t_s, dtype=float)
    a, g = np.asarray(accel_true, dtype=float), np.asarray(gyro_true, dtype=float)
    if a.shape != (t.size, 3) or g.shape != (t.size, 3):
        raise ConfigError(f"simulate_imu: expected (N, 3) arrays for N = {t.size}, got {a.shape}, {g.shape}")
    dt = 1.0 / rate_hz
    rngs = _streams(seed, 9)
    accel, accel_bias, accel_scale = _triad(a, profile.accel, dt, rate_hz, rngs[0:4])
    gyro, gyro_bias, gyro_scale = _triad(g, profile.gyro, dt, rate_hz, rngs[4:8])
    stamps = _jitter(t, profile.rate_jitter_s, dt, rngs[8])
    return ImuMeasurements(
        stamps_s=stamps, accel=accel, gyro=gyro,
        accel_variance=sample_variance(profile.accel, rate_hz),
        gyro_variance=sample_variance(profile.gyro, rate_hz),
        accel_bias=accel_bias, gyro_bias=gyro_bias, accel_scale=accel_scale, gyro_scale=gyro_scale,
    )


def lagged(t_s: Array, x: Array, tau_s: float) -> Array:
    """First-order lag of ``x`` sampled on the uniform grid ``t_s`` (settled at the first sample)."""
    xx = np.asarray(x, dtype=float)
    if tau_s <= 0.0 or xx.size < 2:
        return xx.copy()
    dt = float(t_s[1] - t_s[0])
    k = 1.0 - math.exp(-dt / tau_s)
    out: Array = lfilter([k], [1.0, -(1.0 - k)], xx, zi=[(1.0 - k) * xx[0]])[0]
    return out


def simulate_baro(t_fine_s: Array, pressure_fine_pa: Array, t_sample_s: Array,
                  profile: BaroProfile, *, seed: int) -> BaroMeasurements:
    """Barometer samples at ``t_sample_s`` from the true pressure on the fine uniform grid."""
    rngs = _streams(seed + 7919, 3)  # offset the seed: independent of the IMU streams
    p_lag = np.interp(t_sample_s, t_fine_s, lagged(t_fine_s, pressure_fine_pa, profile.lag_s))
    offset = profile.offset_pa + float(rngs[0].normal()) * profile.offset_sigma_pa
    p = p_lag + offset + rngs[1].normal(0.0, 1.0, p_lag.shape) * profile.noise_pa
    if profile.quantization_pa > 0.0:
        p = np.round(p / profile.quantization_pa) * profile.quantization_pa
    period = float(t_sample_s[1] - t_sample_s[0]) if t_sample_s.size > 1 else 1.0
    stamps = _jitter(np.asarray(t_sample_s, dtype=float), profile.rate_jitter_s, period, rngs[2])
    return BaroMeasurements(stamps_s=stamps, pressure_pa=p, variance_pa2=baro_variance(profile),
                            offset_pa=offset)


def orientation_with_noise(quat_xyzw: Array, sigma_rad: float, *, seed: int) -> Array:
    """Perturb (N, 4) unit quaternions (x, y, z, w) by a small random rotation per sample."""
    q = np.asarray(quat_xyzw, dtype=float)
    if sigma_rad <= 0.0:
        return q.copy()
    rot = _streams(seed + 104729, 1)[0].normal(0.0, sigma_rad, (q.shape[0], 3))
    angle = np.linalg.norm(rot, axis=1)
    half = 0.5 * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(angle[:, None] > 0, rot / angle[:, None], 0.0)
    dq = np.column_stack([axis * np.sin(half)[:, None], np.cos(half)])
    return quat_multiply(q, dq)


def quat_multiply(a: Array, b: Array) -> Array:
    """Hamilton product of (N, 4) quaternions stored (x, y, z, w)."""
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.column_stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])
