"""Checking samples and turning them into measurements (z, R) in the model's body axes.

A sample is refused, with a reason the health report counts, when a field is NaN/inf
(``non_finite``), a covariance is malformed or negative (``bad_covariance``) or a value is
physically absurd (``absurd_value``: specific force, rate or pressure beyond ``limits.*``, an
orientation quaternion far from unit norm), or an IMU axis is at its saturation limit
(``saturated``: ``accel.saturation_mps2``, ``gyro.saturation_rps``). Covariances come from the sample when it gives them
(ROS convention: all zeros or ``None`` = unknown, then the configured noise is used).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

# Physically absurd samples, refused as absurd_value (a broken or mis-scaled driver, not a
# measurement): beyond the largest ranges of MEMS parts (about 400 g and 6000 deg/s).
MAX_ACCEL_MPS2 = 500.0  # |specific force|, m/s^2
MAX_GYRO_RPS = 40.0  # |rate|, rad/s (2300 deg/s: above the +-2000 deg/s range of common IMUs)
ORIENTATION_STD_RAD = 0.02  # pitch std of an orientation message that gives no covariance, rad

Array = NDArray[np.float64]


class SampleRejectedError(Exception):
    """A sample is unusable; ``reason`` is the counted key."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class Measurement:
    sensor: str  # accel | gyro | baro | orientation
    z: Array
    R: Array
    theta_measured: float = 0.0  # rad, orientation only (z is then 0: the model is the wrapped theta - theta_measured)


def _finite(values: Sequence[float]) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in values)


def _vector(values: Sequence[float], n: int) -> Array:
    if len(values) != n or not _finite(values):
        raise SampleRejectedError("non_finite")
    return np.asarray(values, dtype=float)


def covariance(values: Sequence[float] | None) -> Array | None:
    """3x3 covariance or None when not given (None or all zeros).

    Drivers send the same covariance with every message: the check (an eigenvalue
    decomposition) is done once per distinct tuple (:func:`_checked_covariance`)."""
    if values is None:
        return None
    if isinstance(values, tuple):
        try:
            return _checked_covariance(values)
        except TypeError:  # unhashable entries: checked below (and refused)
            pass
    return _check_covariance(values)


def white_gyro_scale_std(cfg: EstimatorConfig) -> float:
    """Scale-factor error (fraction) added per sample to the gyro variance as (value * rate)^2:
    ``gyro.scale_error_std``, or 0 when the consider state ``gyro_scale`` carries it."""
    return 0.0 if cfg.model.consider_gyro_scale else cfg.gyro.scale_error_std


@functools.lru_cache(maxsize=64)
def _checked_covariance(values: tuple[float, ...]) -> Array | None:
    out = _check_covariance(values)
    if out is not None:
        out.setflags(write=False)  # shared between samples
    return out


def _check_covariance(values: Sequence[float]) -> Array | None:
    if len(values) != 9 or not _finite(values):
        raise SampleRejectedError("bad_covariance")
    c = np.asarray(values, dtype=float).reshape(3, 3)
    if not np.any(c):
        return None
    c = 0.5 * (c + c.T)
    if np.any(np.diag(c) < 0.0) or float(np.min(np.linalg.eigvalsh(c))) < -1e-9 * max(
            1.0, float(np.max(c))):
        raise SampleRejectedError("bad_covariance")
    out: Array = c
    return out


def saturated(values: Array, limit: float) -> bool:
    """Whether an axis of ``values`` is at or beyond the saturation ``limit`` (0: no limit)."""
    return limit > 0.0 and float(np.max(np.abs(values))) >= limit


@dataclass(frozen=True)
class SensorFrames:
    r_sb: Array  # v_sensor = r_sb @ v_body
    r_s_from_sensor: Array  # store frame S from the sensor frame


@dataclass(frozen=True)
class CheckedImu:
    """An IMU sample's vectors and covariances after the checks, in the sensor's axes."""

    accel: Array  # (3,) m/s^2, specific force
    gyro: Array  # (3,) rad/s
    accel_cov: Array | None  # 3x3 (m/s^2)^2, None: not given
    gyro_cov: Array | None  # 3x3 (rad/s)^2, None: not given


def check_imu(s: ImuSample, cfg: EstimatorConfig) -> CheckedImu:
    """The sample's values, or :class:`SampleRejectedError` with the reason (module docstring)."""
    if not (isinstance(s.t, int | float) and math.isfinite(s.t)):
        raise SampleRejectedError("non_finite")
    f_s = _vector(s.accel, 3)
    w_s = _vector(s.gyro, 3)
    if float(np.linalg.norm(f_s)) > MAX_ACCEL_MPS2:
        raise SampleRejectedError("absurd_value")
    if float(np.linalg.norm(w_s)) > MAX_GYRO_RPS:
        raise SampleRejectedError("absurd_value")
    if saturated(f_s, cfg.accel.saturation_mps2) or saturated(
            w_s, cfg.gyro.saturation_rps):
        raise SampleRejectedError("saturated")
    return CheckedImu(f_s, w_s, covariance(s.accel_cov), covariance(s.gyro_cov))


def imu_measurements(s: ImuSample, frames: SensorFrames, cfg: EstimatorConfig,
                     ) -> list[Measurement]:
    """Accelerometer (body x, z), gyro (body y) and, when given, orientation (pitch)."""
    c = check_imu(s, cfg)
    f_s, w_s, ca, cg = c.accel, c.gyro, c.accel_cov, c.gyro_cov
    r_bs = frames.r_sb.T
    out: list[Measurement] = []
    f_b = r_bs @ f_s
    if ca is None:
        cov = np.eye(2) * cfg.accel.noise_std ** 2
    else:
        cb = r_bs @ ca @ r_bs.T
        cov = cb[np.ix_([0, 2], [0, 2])]
    out.append(Measurement("accel", np.array([f_b[0], f_b[2]]), cov))
    w_b = r_bs @ w_s
    var = (cfg.gyro.noise_std ** 2 if cg is None
           else float((r_bs @ cg @ r_bs.T)[1, 1]))
    var += (white_gyro_scale_std(cfg) * float(w_b[1])) ** 2
    out.append(Measurement("gyro", np.array([w_b[1]]), np.array([[max(var, 1e-18)]])))
    if s.orientation is not None:
        out.append(_orientation(s, frames, cfg))
    return out


def _orientation(s: ImuSample, frames: SensorFrames, cfg: EstimatorConfig) -> Measurement:
    quat = _vector(s.orientation or (), 4)
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > 0.1:
        raise SampleRejectedError("absurd_value")
    x, y, z, w = quat / norm
    r_enu_sensor = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    r_enu_s = r_enu_sensor @ frames.r_s_from_sensor.T
    theta = math.atan2(float(r_enu_s[2, 0]), float(r_enu_s[0, 0]))
    co = covariance(s.orientation_cov)
    var = ORIENTATION_STD_RAD ** 2 if co is None else float(co[1, 1])
    return Measurement("orientation", np.zeros(1), np.array([[max(var, 1e-18)]]),
                       theta_measured=theta)


def baro_measurement(s: BaroSample, cfg: EstimatorConfig) -> Measurement:
    if not _finite([s.t, s.pressure_pa]):
        raise SampleRejectedError("non_finite")
    if not (cfg.limits.min_pressure_pa <= s.pressure_pa
            <= cfg.limits.max_pressure_pa):
        raise SampleRejectedError("absurd_value")
    var = s.variance_pa2
    if var is not None and (not math.isfinite(var) or var < 0.0):
        raise SampleRejectedError("bad_covariance")
    if var is None or var == 0.0:
        var = cfg.baro.noise_std ** 2
    return Measurement("baro", np.array([float(s.pressure_pa)]), np.array([[float(var)]]))
