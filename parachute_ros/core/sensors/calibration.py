"""Sensor calibration from a log: noise, gyro bias, IMU mounting, saturation limits.

:func:`calibrate` looks at the samples themselves (no model):

* **noise** of every sensor: over the longest still segment (:mod:`.still`) by the Allan
  deviation (white-noise density; barometer: the per-sample std of the detrended pressure);
  without one, from the high-passed residuals (second differences) of the whole record, an
  upper bound since fast motion counts as noise;
* **gyro bias**: the mean rate over the still segment, with its std sigma / sqrt(n);
* **mounting**: the sensor axis along the body's symmetry axis and its sign, from the mean
  specific force on the still segment (the store upright on the pad, or hanging) or, without
  one, over the steady-descent windows (mean |f| near g): +g points from the store towards the
  canopy, the store frame's +z (snapped to a sensor axis within 5 deg; boards mounted at an
  angle keep the measured direction). The pitch axis (store y) is the principal direction of the
  rate across the symmetry axis; its sign is not observable this way and is taken positive;
* **saturation**: a flat top, at least ``flat_top_samples`` samples in a row at the record's
  largest magnitude (within ``flat_top_tol``, above 4 g or 4 rad/s), is the sensor's limit.

Each finding carries the reason (``how``); what the log cannot tell stays None with the reason
in ``notes``. :func:`estimator_updates` turns a calibration into estimator parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.sensors import still
from parachute_ros.core.sensors.still import G0, StillCriteria

Array = NDArray[np.float64]
AXES = ("x", "y", "z")


@dataclass
class Calibration:
    imu_rate_hz: float | None = None
    baro_rate_hz: float | None = None
    still_s: tuple[float, float] | None = None  # the still segment used (stamps s)
    accel_density: float | None = None  # (m/s^2)/sqrt(Hz), one-sided
    gyro_density: float | None = None  # (rad/s)/sqrt(Hz)
    baro_noise_pa: float | None = None  # per-sample std, Pa
    gyro_bias_rps: tuple[float, float, float] | None = None  # sensor axes
    gyro_bias_std_rps: float | None = None
    symmetry_axis: str | None = None  # signed sensor axis of the store's +z (towards the canopy)
    pitch_axis: str | None = None  # sensor axis of the store's y (sign taken +)
    mounting_rpy_deg: tuple[float, float, float] | None = None
    accel_limit_mps2: float | None = None
    gyro_limit_rps: float | None = None
    how: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _rate(t: Array) -> float:
    return 1.0 / float(np.median(np.diff(t)))


def _flat_top(values: Array, *, samples: int, tol: float, floor: float) -> float | None:
    """The largest magnitude of ``values`` (N, 3) if some axis stays at it (within ``tol``) for
    ``samples`` consecutive samples and it is above ``floor``: a clipped signal, not the tail of
    a noisy one nor the quantised plateau of a gentle peak (4 g, 4 rad/s: below, no MEMS range)."""
    top = float(np.max(np.abs(values)))
    if top <= floor:
        return None
    at_top = np.abs(values) >= top * (1.0 - tol)
    for j in range(values.shape[1]):
        run = 0
        for flag in at_top[:, j]:
            run = run + 1 if flag else 0
            if run >= samples:
                return top
    return None


def _signed_axis(v: Array) -> str:
    k = int(np.argmax(np.abs(v)))
    return ("+" if v[k] > 0 else "-") + AXES[k]


def _unit(a: str) -> Array:
    e = np.zeros(3)
    e[AXES.index(a[1])] = 1.0 if a[0] == "+" else -1.0
    return e


def _snap(v: Array, max_deg: float) -> tuple[Array, str | None]:
    """``v`` normalised, replaced by the nearest signed sensor axis within ``max_deg``."""
    u = v / np.linalg.norm(v)
    axis = _signed_axis(u)
    if math.degrees(math.acos(min(1.0, abs(float(np.max(np.abs(u))))))) <= max_deg:
        return _unit(axis), axis
    return u, None


def rpy_from_rows(r: Array) -> tuple[float, float, float]:
    """roll, pitch, yaw (deg) of a rotation whose rows are the store axes in sensor coordinates
    (r_s_from_sensor = core.kinematics.rpy_matrix of ``imu.mounting_rpy_deg``)."""
    pitch_deg = math.degrees(-math.asin(max(-1.0, min(1.0, float(r[2, 0])))))
    if abs(abs(float(r[2, 0])) - 1.0) < 1e-9:  # gimbal lock: yaw 0
        roll, yaw = math.degrees(math.atan2(-r[1, 2], r[1, 1])), 0.0
    else:
        roll, yaw = math.degrees(math.atan2(r[2, 1], r[2, 2])), math.degrees(math.atan2(r[1, 0], r[0, 0]))
    return (round(roll, 6) + 0.0, round(pitch_deg, 6) + 0.0, round(yaw, 6) + 0.0)


def mounting_from_axes(symmetry: str | Array, pitch: str | Array) -> tuple[float, float, float]:
    """``imu.mounting_rpy_deg`` whose store +z is the sensor direction ``symmetry`` and store +y
    the sensor direction ``pitch`` (signed axis names such as '-x', or unit vectors)."""
    r = np.empty((3, 3))
    r[2] = _unit(symmetry) if isinstance(symmetry, str) else symmetry
    y = _unit(pitch) if isinstance(pitch, str) else pitch
    r[1] = y - float(np.dot(y, r[2])) * r[2]
    r[1] /= np.linalg.norm(r[1])
    r[0] = np.cross(r[1], r[2])
    return rpy_from_rows(r)


DEFAULT_CRITERIA = StillCriteria()


def calibrate(imu_t: Array, accel: Array, gyro: Array, baro_t: Array, pressure: Array, *,
              crit: StillCriteria = DEFAULT_CRITERIA, flat_top_samples: int = 3,
              flat_top_tol: float = 1e-3, epoch_s: float = 0.0, all_still: bool = False) -> Calibration:
    """Calibration from IMU samples (stamps s, specific force m/s^2 (N, 3) and rate rad/s
    (N, 3), sensor axes) and barometer samples (stamps s, Pa); see the module docstring.
    ``epoch_s``: stamp of time 0 of the log's clock, for the times in the texts. ``all_still``:
    the samples are one still segment already (those the still monitor held,
    core/sensors/still_record.py): no segment search."""
    cal = Calibration()
    has_imu, has_baro = imu_t.size > 10, baro_t.size > 10
    if all_still and (has_imu or has_baro):
        stamps = imu_t if has_imu else baro_t
        segments = [(0, stamps.size)]
        cal.imu_rate_hz = _rate(imu_t) if has_imu else None
    elif has_imu:
        cal.imu_rate_hz = _rate(imu_t)
        mask = still.still_imu_mask(imu_t, accel, gyro, crit)
        if has_baro:  # and constant pressure: a steady descent has |f| = g and no rotation too
            mask &= still.on_stamps(baro_t, still.still_baro_mask(baro_t, pressure, crit), imu_t)
        segments = still.runs(imu_t, mask, min_duration_s=crit.min_duration_s)
    elif has_baro:
        segments = still.runs(baro_t, still.still_baro_mask(baro_t, pressure, crit),
                              min_duration_s=crit.min_duration_s)
    else:
        cal.notes.append("no IMU and no barometer samples: nothing to calibrate")
        return cal
    if has_baro:
        cal.baro_rate_hz = _rate(baro_t)
    stamps = imu_t if has_imu else baro_t
    if segments:
        a, b = segments[0]
        cal.still_s = (float(stamps[a]), float(stamps[b - 1]))
    else:
        cal.notes.append(f"no still segment of {crit.min_duration_s:g} s or more (|f| within "
                         f"{crit.accel_tol_mps2:g} m/s^2 of g, rate below {crit.gyro_tol_rps:g} rad/s)")
    if has_imu:
        _imu_noise(cal, imu_t - epoch_s, accel, gyro, segments)
        _mounting(cal, imu_t, accel, gyro, segments, crit)
        _limits(cal, accel, gyro, flat_top_samples, flat_top_tol)
    if has_baro:
        _baro_noise(cal, baro_t, pressure)
    return cal


def _imu_noise(cal: Calibration, t: Array, accel: Array, gyro: Array,
               segments: list[tuple[int, int]]) -> None:
    rate = float(cal.imu_rate_hz or 1.0)
    if segments:
        a, b = segments[0]
        cal.accel_density = float(np.median([still.noise_density_from_allan(accel[a:b, j], rate)
                                             for j in range(3)]))
        cal.gyro_density = float(np.median([still.noise_density_from_allan(gyro[a:b, j], rate)
                                            for j in range(3)]))
        n = b - a
        bias = gyro[a:b].mean(axis=0)
        cal.gyro_bias_rps = (float(bias[0]), float(bias[1]), float(bias[2]))
        cal.gyro_bias_std_rps = float(np.median(gyro[a:b].std(axis=0))) / math.sqrt(n)
        where = f"the still segment {t[a]:.2f}..{t[b - 1]:.2f} s ({n} samples)"
        cal.how["imu_noise"] = f"Allan deviation over {where}, median of the three axes"
        cal.how["gyro_bias"] = f"mean rate over {where}; std sigma/sqrt(n)"
    else:
        cal.accel_density = float(np.median([still.highpass_density(accel[:, j], rate) for j in range(3)]))
        cal.gyro_density = float(np.median([still.highpass_density(gyro[:, j], rate) for j in range(3)]))
        cal.how["imu_noise"] = ("second differences of the whole record (no still segment): an upper "
                                "bound, motion faster than the sampling counts as noise")
        cal.notes.append("gyro bias: cannot tell without a still segment (the filter estimates it)")


def _baro_noise(cal: Calibration, t: Array, p: Array) -> None:
    rate = float(cal.baro_rate_hz or 1.0)
    if cal.still_s is not None:
        sel = (t >= cal.still_s[0]) & (t <= cal.still_s[1])
        if np.count_nonzero(sel) > 10:
            ts, ps = t[sel], p[sel]
            resid = ps - np.polyval(np.polyfit(ts - ts[0], ps, 1), ts - ts[0])
            cal.baro_noise_pa = float(np.std(resid))
            cal.how["baro_noise"] = f"std of the detrended pressure over the still segment ({ts.size} samples)"
            return
    cal.baro_noise_pa = still.highpass_density(p, rate) * math.sqrt(rate / 2.0)
    cal.how["baro_noise"] = "second differences of the whole record (no still barometer segment): an upper bound"


def _mounting(cal: Calibration, t: Array, accel: Array, gyro: Array,
              segments: list[tuple[int, int]], crit: StillCriteria, snap_deg: float = 5.0) -> None:
    if segments:  # the earliest still segment: the pad or the crane (after landing it may lie)
        a, b = min(segments)
        f = accel[a:b].mean(axis=0)
        source = f"the still segment {t[a]:.2f}..{t[b - 1]:.2f} s (mean specific force)"
    else:
        mean, _ = still._window_stats(t, accel, 2.0)
        steady = np.abs(np.linalg.norm(mean, axis=1) - G0) < 0.15 * G0
        if np.count_nonzero(steady) < max(10, int(0.1 * t.size)):
            cal.notes.append("mounting: cannot tell (no still segment and no steady-descent windows "
                             "with a mean specific force near g)")
            return
        f = mean[steady].mean(axis=0)
        source = f"{np.count_nonzero(steady)} steady-descent samples (mean specific force)"
    norm = float(np.linalg.norm(f))
    if abs(norm - G0) > 0.2 * G0:
        cal.notes.append(f"mounting: cannot tell: over {source} |f| = {norm:.2f} m/s^2, not about g")
        return
    u, axis = _snap(f, snap_deg)
    cal.symmetry_axis = axis if axis is not None else "[" + ", ".join(f"{v:.4f}" for v in u) + "]"
    # pitch axis: the principal direction of the rate perpendicular to the symmetry axis
    w = gyro - np.outer(gyro @ u, u)
    w = w[np.linalg.norm(gyro, axis=1) > crit.gyro_tol_rps]
    if w.shape[0] < 10:
        cal.notes.append("mounting: the pitch axis cannot be told (no rotation in the log): taken along "
                         "the first sensor axis perpendicular to the symmetry axis")
        w = np.array([np.eye(3)[int(np.argmin(np.abs(u)))]] * 2)
    evals, evecs = np.linalg.eigh(w.T @ w / w.shape[0])
    y = evecs[:, -1]
    y = y if y[int(np.argmax(np.abs(y)))] > 0 else -y
    y, paxis = _snap(y - float(np.dot(y, u)) * u, snap_deg)
    cal.pitch_axis = paxis if paxis is not None else "[" + ", ".join(f"{v:.4f}" for v in y) + "]"
    ratio = float(evals[-1] / max(evals[-2], 1e-30)) if evals.size > 1 else math.inf
    cal.mounting_rpy_deg = mounting_from_axes(u, y)
    cal.how["mounting"] = (
        f"store +z (towards the canopy) = sensor {cal.symmetry_axis} from {source} "
        f"{np.round(f, 3).tolist()} m/s^2{' (within ' + str(snap_deg) + ' deg of the axis)' if axis else ''}; "
        f"store y = sensor "
        f"{cal.pitch_axis}: principal rate direction across it (variance ratio {ratio:.1f}: near 1 the "
        "motion does not single out a pitch plane); its sign is not observable and taken +")


def _limits(cal: Calibration, accel: Array, gyro: Array, samples: int, tol: float) -> None:
    cal.accel_limit_mps2 = _flat_top(accel, samples=samples, tol=tol, floor=4.0 * G0)
    cal.gyro_limit_rps = _flat_top(gyro, samples=samples, tol=tol, floor=4.0)
    for name, value in (("accelerometer", cal.accel_limit_mps2), ("gyro", cal.gyro_limit_rps)):
        if value is None:
            cal.notes.append(f"{name}: no flat top ({samples} samples in a row at the largest magnitude): "
                             "no saturation seen, no limit set")


def estimator_updates(cal: Calibration) -> dict[str, Any]:
    """Estimator parameters from a calibration (per-sample noise at the log's rates, saturation
    limits just below the flat tops)."""
    out: dict[str, Any] = {}
    if cal.accel_density is not None and cal.imu_rate_hz:
        out["accel.noise_std"] = cal.accel_density * math.sqrt(cal.imu_rate_hz / 2.0)
    if cal.gyro_density is not None and cal.imu_rate_hz:
        out["gyro.noise_std"] = cal.gyro_density * math.sqrt(cal.imu_rate_hz / 2.0)
    if cal.baro_noise_pa is not None:
        out["baro.noise_std"] = max(cal.baro_noise_pa, 1e-3)
    if cal.accel_limit_mps2 is not None:
        out["accel.saturation_mps2"] = cal.accel_limit_mps2 * (1.0 - 1e-4)
    if cal.gyro_limit_rps is not None:
        out["gyro.saturation_rps"] = cal.gyro_limit_rps * (1.0 - 1e-4)
    return out
