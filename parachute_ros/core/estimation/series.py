"""A run's samples as arrays, and their measurements (z, R) computed for all samples at once.

The offline estimator (:mod:`.stream`) takes a :class:`SampleSeries`: the IMU and barometer
samples as columns (the bag reader decodes them so, without one Python object per message) and
the order in which the filter sees them. :func:`measurements` performs the checks and the
conversion of :func:`.sensors.imu_measurements` and :func:`.sensors.baro_measurement` on whole
columns; a sample those functions would refuse, or one with an orientation, is marked ``slow``:
the estimator gives it to its per-sample path (``process_imu``/``process_baro``), which counts
the refusal with its reason or fuses the orientation, exactly as for a live sample.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.kernel import ACCEL, BARO, GYRO
from parachute_ros.core.estimation.sensors import SensorFrames, white_gyro_scale_std
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
IMU, BAROMETER = 0, 1  # SampleSeries.kind


@dataclass(frozen=True)
class ImuColumns:
    t: Array  # (N,) s
    accel: Array  # (N, 3) m/s^2, specific force, sensor frame
    gyro: Array  # (N, 3) rad/s, sensor frame
    accel_cov: Array  # (N, 9) (m/s^2)^2, all zero = not given
    gyro_cov: Array  # (N, 9) (rad/s)^2, all zero = not given
    orientation: Array  # (N, 4) x y z w; rows of NaN where not given
    orientation_cov: Array  # (N, 9) rad^2; [:, 0] == -1 where no orientation is given

    def sample(self, i: int) -> ImuSample:
        def cov(row: Array) -> tuple[float, ...] | None:
            return tuple(row.tolist()) if np.any(row) else None
        has_ori = self.orientation_cov[i, 0] != -1.0
        a, g, q = self.accel[i].tolist(), self.gyro[i].tolist(), self.orientation[i].tolist()
        return ImuSample(t=float(self.t[i]), accel=(a[0], a[1], a[2]), gyro=(g[0], g[1], g[2]),
                         accel_cov=cov(self.accel_cov[i]), gyro_cov=cov(self.gyro_cov[i]),
                         orientation=(q[0], q[1], q[2], q[3]) if has_ori else None,
                         orientation_cov=cov(self.orientation_cov[i]) if has_ori else None)


@dataclass(frozen=True)
class BaroColumns:
    t: Array  # (M,) s
    pressure_pa: Array  # (M,) Pa
    variance_pa2: Array  # (M,) Pa^2, NaN or 0 = not given (a NaN in a message: inf, refused)

    def sample(self, i: int) -> BaroSample:
        var = float(self.variance_pa2[i])
        return BaroSample(t=float(self.t[i]), pressure_pa=float(self.pressure_pa[i]),
                          variance_pa2=None if math.isnan(var) else var)


def empty_imu() -> ImuColumns:
    z3, z9 = np.zeros((0, 3)), np.zeros((0, 9))
    return ImuColumns(np.zeros(0), z3, z3, z9, z9, np.zeros((0, 4)), z9)


def empty_baro() -> BaroColumns:
    return BaroColumns(np.zeros(0), np.zeros(0), np.zeros(0))


@dataclass(frozen=True)
class SampleSeries:
    imu: ImuColumns
    baro: BaroColumns
    kind: IntArray  # (K,) IMU or BAROMETER, in the order the filter takes them
    index: IntArray  # (K,) row in imu or baro

    def __len__(self) -> int:
        return int(self.kind.size)

    @property
    def t(self) -> Array:
        return np.where(self.kind == IMU, _take(self.imu.t, self.index, self.kind == IMU),
                        _take(self.baro.t, self.index, self.kind == BAROMETER))

    def select(self, mask: NDArray[np.bool_]) -> SampleSeries:
        """The samples where ``mask`` (K,) holds, in order."""
        return SampleSeries(self.imu, self.baro, self.kind[mask], self.index[mask])

    def part(self, start: int, stop: int) -> SampleSeries:
        """Samples start..stop-1 (same columns)."""
        return SampleSeries(self.imu, self.baro, self.kind[start:stop], self.index[start:stop])

    def sample(self, k: int) -> ImuSample | BaroSample:
        i = int(self.index[k])
        return self.imu.sample(i) if self.kind[k] == IMU else self.baro.sample(i)

    @classmethod
    def in_stamp_order(cls, imu: ImuColumns, baro: BaroColumns, *,
                       keys: tuple[IntArray, IntArray] | None = None) -> SampleSeries:
        """Both columns merged by stamp, IMU first on equal stamps (stable). ``keys``: the
        (IMU, baro) stamps in integer ns to sort by instead (two stamps a few ns apart can be
        the same float s at epoch scale; a bag's order is that of the ns)."""
        t = np.concatenate([imu.t, baro.t]) if keys is None else np.concatenate(keys)
        kind = np.concatenate([np.full(imu.t.size, IMU), np.full(baro.t.size, BAROMETER)])
        index = np.concatenate([np.arange(imu.t.size), np.arange(baro.t.size)])
        order = np.lexsort((kind, t if keys is not None else np.nan_to_num(t, nan=np.inf)))
        return cls(imu, baro, kind[order].astype(np.int64), index[order].astype(np.int64))

    @classmethod
    def from_samples(cls, samples: Iterable[ImuSample | BaroSample]) -> SampleSeries:
        """The samples as columns, in the given order."""
        imu: list[ImuSample] = []
        baro: list[BaroSample] = []
        kind: list[int] = []
        index: list[int] = []
        for s in samples:
            if isinstance(s, ImuSample):
                kind.append(IMU)
                index.append(len(imu))
                imu.append(s)
            else:
                kind.append(BAROMETER)
                index.append(len(baro))
                baro.append(s)
        return cls(_imu_columns(imu), _baro_columns(baro), np.array(kind, dtype=np.int64),
                   np.array(index, dtype=np.int64))


def _take(values: Array, index: IntArray, mask: NDArray[np.bool_]) -> Array:
    out = np.full(index.size, np.nan)
    out[mask] = values[index[mask]]
    return out


def _rows(values: list[tuple[float, ...] | None], width: int, fill: float) -> Array:
    out = np.full((len(values), width), fill)
    for i, v in enumerate(values):
        if v is not None:
            out[i, :len(v)] = v if len(v) == width else np.nan
    return out


def _imu_columns(s: list[ImuSample]) -> ImuColumns:
    if not s:
        return empty_imu()
    ori_cov = _rows([x.orientation_cov if x.orientation is not None else None for x in s], 9, 0.0)
    ori_cov[[x.orientation is None for x in s], 0] = -1.0
    return ImuColumns(
        t=np.array([x.t for x in s], dtype=float), accel=_rows([x.accel for x in s], 3, np.nan),
        gyro=_rows([x.gyro for x in s], 3, np.nan), accel_cov=_rows([x.accel_cov for x in s], 9, 0.0),
        gyro_cov=_rows([x.gyro_cov for x in s], 9, 0.0),
        orientation=_rows([x.orientation for x in s], 4, np.nan), orientation_cov=ori_cov)


def _baro_columns(s: list[BaroSample]) -> BaroColumns:
    if not s:
        return empty_baro()
    # None (not given) -> NaN; a given NaN -> inf, refused as bad_covariance like the sample
    var = [math.nan if x.variance_pa2 is None else
           (math.inf if math.isnan(x.variance_pa2) else x.variance_pa2) for x in s]
    return BaroColumns(np.array([x.t for x in s], dtype=float),
                       np.array([x.pressure_pa for x in s], dtype=float), np.array(var, dtype=float))


@dataclass(frozen=True)
class MeasurementColumns:
    """Per sample of a series: up to two measurements (sensor codes of :mod:`.kernel`)."""

    slow: NDArray[np.bool_]  # (K,) take the per-sample path
    count: IntArray  # (K,) measurements of the sample (0..2)
    sensors: IntArray  # (K, 2)
    z: Array  # (K, 2, 2): z[k, j, :m]
    R: Array  # (K, 2, 2, 2): R[k, j, :m, :m]


def _covariances(cov: Array) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """(symmetrised 3x3, given, bad) as sensors._covariance for each row of (N, 9)."""
    c = cov.reshape(-1, 3, 3)
    finite = np.all(np.isfinite(c), axis=(1, 2))
    given = np.any(c != 0.0, axis=(1, 2)) | ~finite
    c = 0.5 * (c + np.swapaxes(c, 1, 2))
    bad = ~finite
    check = given & finite
    if np.any(check):
        flat = c[check].reshape(-1, 9)
        if bool(np.all(flat == flat[0])):  # the usual case: one covariance for every message
            rows, inverse = flat[:1], np.zeros(flat.shape[0], dtype=np.int64)
        else:
            rows, inverse = np.unique(flat, axis=0, return_inverse=True)
        m = rows.reshape(-1, 3, 3)
        scale = np.maximum(1.0, np.max(m, axis=(1, 2)))
        neg = np.any(np.diagonal(m, axis1=1, axis2=2) < 0.0, axis=1) | (
            np.min(np.linalg.eigvalsh(m), axis=1) < -1e-9 * scale)
        bad[check] = neg[inverse.reshape(-1)]
    return c, given & ~bad, bad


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
        ok &= np.linalg.norm(f_s, axis=1) <= cfg.limits.max_accel_mps2
        ok &= np.linalg.norm(w_s, axis=1) <= cfg.limits.max_gyro_rps
        for values, limit in ((f_s, cfg.accel.saturation_mps2),
                              (w_s, cfg.gyro.saturation_rps)):
            if limit > 0.0:  # saturated samples: refused (counted) by the per-sample path
                ok &= np.max(np.abs(values), axis=1) < limit
    ca, ca_given, ca_bad = _covariances(a.accel_cov[i])
    cg, cg_given, cg_bad = _covariances(a.gyro_cov[i])
    ok &= ~ca_bad & ~cg_bad
    with_orientation = (a.orientation_cov[i, 0] != -1.0) & cfg.orientation.enabled
    slow[rows] = ~ok | with_orientation
    r_bs = frames.r_sb.T
    j = np.zeros(rows.size, dtype=np.int64)
    if cfg.accel.enabled:
        f_b = np.einsum("ij,kj->ki", r_bs, f_s)
        cb = np.einsum("ij,kjl,ml->kim", r_bs, ca, r_bs)[:, [0, 2]][:, :, [0, 2]]
        cov = np.where(ca_given[:, None, None], cb, np.eye(2) * cfg.accel.noise_std ** 2)
        sensors[rows, 0] = ACCEL
        z[rows, 0, 0], z[rows, 0, 1] = f_b[:, 0], f_b[:, 2]
        R[rows, 0] = cov
        j += 1
    if cfg.gyro.enabled:
        w_b = np.einsum("ij,kj->ki", r_bs, w_s)[:, 1]
        var_m = np.einsum("j,kjl,l->k", r_bs[1], cg, r_bs[1])
        var = np.where(cg_given, var_m, cfg.gyro.noise_std ** 2)
        var = np.maximum(var + (white_gyro_scale_std(cfg) * w_b) ** 2, 1e-18)
        sensors[rows, j] = GYRO
        z[rows, j, 0] = w_b
        R[rows, j, 0, 0] = var
        j += 1
    count[rows] = j
