"""The measurements (z, R) of a whole :class:`~parachute_ros.core.sensors.series.SampleSeries`.

:func:`measurements` performs the checks and the conversion of :func:`.sensors.imu_measurements`
and :func:`.sensors.baro_measurement` on whole columns; a sample those functions would refuse,
or one with an orientation, is marked ``slow``: the estimator gives it to its per-sample path
(``process_imu``/``process_baro``), which counts the refusal with its reason or fuses the
orientation, exactly as for a live sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.kernel import ACCEL, BARO, GYRO
from parachute_ros.core.estimation.sensors import (
    MAX_ACCEL_MPS2,
    MAX_GYRO_RPS,
    SampleRejectedError,
    SensorFrames,
    covariance,
    white_gyro_scale_std,
)
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class MeasurementColumns:
    """Per sample of a series: up to two measurements (sensor codes of :mod:`.kernel`)."""

    slow: NDArray[np.bool_]  # (K,) take the per-sample path
    count: IntArray  # (K,) measurements of the sample (0..2)
    sensors: IntArray  # (K, 2)
    z: Array  # (K, 2, 2): z[k, j, :m]
    R: Array  # (K, 2, 2, 2): R[k, j, :m, :m]


def _covariances(cov: Array) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """(symmetrised 3x3, given, bad) for each row of (N, 9): the check of
    :func:`.sensors.covariance`, once per distinct row (drivers send one covariance with every
    message)."""
    if not cov.shape[0]:
        return cov.reshape(-1, 3, 3), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    if bool(np.all(cov == cov[0])):
        rows, inverse = cov[:1], np.zeros(cov.shape[0], dtype=np.int64)
    else:
        rows, inverse = np.unique(cov, axis=0, return_inverse=True)
    given, bad = np.zeros(rows.shape[0], dtype=bool), np.zeros(rows.shape[0], dtype=bool)
    for j, row in enumerate(rows):
        try:
            given[j] = covariance(tuple(row.tolist())) is not None
        except SampleRejectedError:
            bad[j] = True
    c = cov.reshape(-1, 3, 3)
    inverse = inverse.reshape(-1)
    return 0.5 * (c + np.swapaxes(c, 1, 2)), given[inverse], bad[inverse]


def measurements(series: SampleSeries, frames: SensorFrames, cfg: EstimatorConfig
                 ) -> MeasurementColumns:
    """The measurements of every sample (see the module docstring)."""
    k = len(series)
    slow = np.zeros(k, dtype=bool)
    count = np.zeros(k, dtype=np.int64)
    sensors = np.zeros((k, 2), dtype=np.int64)
    z, R = np.zeros((k, 2, 2)), np.zeros((k, 2, 2, 2))
    imu_rows = np.flatnonzero(series.kind == IMU)
    if imu_rows.size:
        _imu(series, imu_rows, frames, cfg, slow, count, sensors, z, R)
    baro_rows = np.flatnonzero(series.kind == BAROMETER)
    if baro_rows.size:
        b = series.baro
        i = series.index[baro_rows]
        p, t, var = b.pressure_pa[i], b.t[i], b.variance_pa2[i]
        ok = (np.isfinite(t) & np.isfinite(p) & (p >= cfg.limits.min_pressure_pa)
              & (p <= cfg.limits.max_pressure_pa) & ~(np.isfinite(var) & (var < 0.0))
              & ~np.isinf(var))
        var = np.where(np.isnan(var) | (var == 0.0), cfg.baro.noise_std ** 2, var)
        slow[baro_rows] = ~ok
        count[baro_rows] = 1
        sensors[baro_rows, 0] = BARO
        z[baro_rows, 0, 0] = p
        R[baro_rows, 0, 0, 0] = var
    return MeasurementColumns(slow, count, sensors, z, R)


def _imu(series: SampleSeries, rows: IntArray, frames: SensorFrames, cfg: EstimatorConfig,
         slow: NDArray[np.bool_], count: IntArray, sensors: IntArray, z: Array, R: Array) -> None:
    a = series.imu
    i = series.index[rows]
    f_s, w_s, t = a.accel[i], a.gyro[i], a.t[i]
    ok = np.isfinite(t) & np.all(np.isfinite(f_s), axis=1) & np.all(np.isfinite(w_s), axis=1)
    with np.errstate(invalid="ignore"):
        ok &= np.linalg.norm(f_s, axis=1) <= MAX_ACCEL_MPS2
        ok &= np.linalg.norm(w_s, axis=1) <= MAX_GYRO_RPS
        for values, limit in ((f_s, cfg.accel.saturation_mps2),
                              (w_s, cfg.gyro.saturation_rps)):
            if limit > 0.0:  # saturated samples: refused (counted) by the per-sample path
                ok &= np.max(np.abs(values), axis=1) < limit
    ca, ca_given, ca_bad = _covariances(a.accel_cov[i])
    cg, cg_given, cg_bad = _covariances(a.gyro_cov[i])
    ok &= ~ca_bad & ~cg_bad
    slow[rows] = ~ok | (a.orientation_cov[i, 0] != -1.0)  # with an orientation
    r_bs = frames.r_sb.T
    f_b = np.einsum("ij,kj->ki", r_bs, f_s)
    cb = np.einsum("ij,kjl,ml->kim", r_bs, ca, r_bs)[:, [0, 2]][:, :, [0, 2]]
    sensors[rows, 0] = ACCEL
    z[rows, 0, 0], z[rows, 0, 1] = f_b[:, 0], f_b[:, 2]
    R[rows, 0] = np.where(ca_given[:, None, None], cb, np.eye(2) * cfg.accel.noise_std ** 2)
    w_b = np.einsum("ij,kj->ki", r_bs, w_s)[:, 1]
    var_m = np.einsum("j,kjl,l->k", r_bs[1], cg, r_bs[1])
    var = np.where(cg_given, var_m, cfg.gyro.noise_std ** 2)
    sensors[rows, 1] = GYRO
    z[rows, 1, 0] = w_b
    R[rows, 1, 0, 0] = np.maximum(var + (white_gyro_scale_std(cfg) * w_b) ** 2, 1e-18)
    count[rows] = 2
