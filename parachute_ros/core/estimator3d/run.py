"""The 3-D filter over arrays of samples: states and covariances at every IMU sample."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .estimator import Counts, Estimator3D
from .state import N_E, N_X

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Run3D:
    t: Array  # (K,) s, IMU stamps with an estimate
    x: Array  # (K, N_X) nominal states
    P: Array  # (K, N_E, N_E) error covariances
    counts: Counts
    nis: dict[str, Array]


def _as_var(v: float | Array, n: int) -> Array:
    return np.broadcast_to(np.asarray(v, dtype=float), (n,))


def run_arrays(est: Estimator3D, t_imu: Array, accel: Array, gyro: Array, accel_var: float | Array,
               gyro_var: float | Array, t_baro: Array, pressure: Array, baro_var: float | Array) -> Run3D:
    """Feed the samples in stamp order (pressure first on equal stamps); IMU axes as sensed."""
    n, m = t_imu.size, t_baro.size
    av, gv, bv = _as_var(accel_var, n), _as_var(gyro_var, n), _as_var(baro_var, m)
    xs = np.full((n, N_X), math.nan)
    ps = np.full((n, N_E, N_E), math.nan)
    ok = np.zeros(n, dtype=bool)
    j = 0
    for i in range(n):
        while j < m and t_baro[j] <= t_imu[i]:
            est.baro(float(t_baro[j]), float(pressure[j]), float(bv[j]))
            j += 1
        if est.imu(float(t_imu[i]), accel[i], gyro[i], float(av[i]), float(gv[i])) and est.ready:
            xs[i], ps[i], ok[i] = est.x, est.P, True
    return Run3D(t_imu[ok], xs[ok], ps[ok], est.counts,
                 {k: np.asarray(v, dtype=float) for k, v in est.nis.items()})
