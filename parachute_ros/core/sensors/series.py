"""A run's IMU and barometer samples as columns, and the order a filter sees them in.

:class:`SampleSeries` is what the bag reader returns (:func:`parachute_ros.bag.reader.read_series`,
decoded column-wise without one Python object per message) and what the offline runs take: an
:class:`ImuColumns` and a :class:`BaroColumns` plus, per sample in order, its kind (``IMU`` or
``BAROMETER``) and its row in those columns. Units: stamps in s, specific force in m/s^2 and
rates in rad/s in the sensor frame, pressure in Pa; covariances as given by the sensor (9 values
row-major per IMU vector; a NaN row means not given, a barometer variance of NaN not given, inf
given as NaN and so refused downstream).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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
