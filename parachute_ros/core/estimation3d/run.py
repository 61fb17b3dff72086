"""The 3-D filter over arrays of samples: states and covariances at every IMU sample.

:func:`run_arrays` feeds :class:`.estimator.Estimator3D` sample by sample (either path);
:func:`run_compiled` runs the same steps in one compiled loop (the offline default). Both keep
the leading ``cov_block`` x ``cov_block`` block of each sample's error covariance (default all
N_E; :data:`.state.N_OUT_E` is what the outputs and the NEES read: 121 of the 441 numbers, a
300 s 400 Hz run's covariances in 116 MB instead of 423 MB).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d import ukf
from parachute_ros.core.estimation3d.estimator import NUMERICAL_FAILURES, Counts, Estimator3D
from parachute_ros.core.estimation3d.model import FilterModel
from parachute_ros.core.estimation3d.state import N_E, N_X
from parachute_ros.core.jit import jit, jit_nogil

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Run3D:
    t: Array  # (K,) s, IMU stamps with an estimate
    x: Array  # (K, N_X) nominal states
    P: Array  # (K, b, b) leading block of the error covariances (b = cov_block, N_E by default)
    counts: Counts
    nis: dict[str, Array]


def _as_var(v: float | Array, n: int) -> Array:
    return np.broadcast_to(np.asarray(v, dtype=float), (n,))


def _block(cov_block: int) -> int:
    if not 0 < cov_block <= N_E:
        raise ValueError(f"cov_block: expected 1..{N_E}, got {cov_block!r}")
    return int(cov_block)


def run_arrays(est: Estimator3D, t_imu: Array, accel: Array, gyro: Array, accel_var: float | Array,
               gyro_var: float | Array, t_baro: Array, pressure: Array, baro_var: float | Array, *,
               cov_block: int = N_E) -> Run3D:
    """Feed the samples in stamp order (pressure first on equal stamps); IMU axes as sensed."""
    n, m, b = t_imu.size, t_baro.size, _block(cov_block)
    av, gv, bv = _as_var(accel_var, n), _as_var(gyro_var, n), _as_var(baro_var, m)
    xs = np.full((n, N_X), math.nan)
    ps = np.full((n, b, b), math.nan)
    ok = np.zeros(n, dtype=bool)
    j = 0
    for i in range(n):
        while j < m and t_baro[j] <= t_imu[i]:
            try:
                est.baro(float(t_baro[j]), float(pressure[j]), float(bv[j]))
            except NUMERICAL_FAILURES:
                _failed(est)
            j += 1
        try:
            stepped = est.imu(float(t_imu[i]), accel[i], gyro[i], float(av[i]), float(gv[i]))
        except NUMERICAL_FAILURES:
            _failed(est)
            continue
        if stepped and est.ready:
            xs[i], ps[i], ok[i] = est.x, est.P[:b, :b], True
    return Run3D(t_imu[ok], xs[ok], ps[ok], est.counts,
                 {k: np.asarray(v, dtype=float) for k, v in est.nis.items()})


def _failed(est: Estimator3D) -> None:
    """A step raised (:data:`NUMERICAL_FAILURES`): the sample is lost, the filter resets (counted)
    and the next IMU sample initialises it again, as after a non-finite state."""
    est.counts.resets += 1
    est.t = math.nan


class Samples3D(NamedTuple):
    """The samples of one run, each sensor's in stamp order (IMU axes as sensed)."""
    t_imu: Array  # (n,) IMU stamps, s
    accel: Array  # (n, 3) specific force, m/s^2
    gyro: Array  # (n, 3) angular rate, rad/s
    accel_var: Array  # (n,) accelerometer noise variance per axis, (m/s^2)^2
    gyro_var: Array  # (n,) gyro noise variance per axis, (rad/s)^2
    t_baro: Array  # (m,) barometer stamps, s
    pressure: Array  # (m,) static pressure, Pa
    baro_var: Array  # (m,) its noise variance, Pa^2


class Constants3D(NamedTuple):
    """What every step of a run uses besides the model."""
    ut: ukf.Unscented  # sigma-point weights and the covariance repair floor
    qd: Array  # (N_E,) process-noise density: Q = diag(qd) dt over an IMU interval dt (s)
    model_var: float  # accelerometer model error added to each axis's noise variance, (m/s^2)^2
    gate_imu: float  # NIS gate of an IMU sample (6 dof chi-square quantile); 0: none
    gate_baro: float  # NIS gate of a pressure (1 dof); 0: none


#: slots of :attr:`Buffers3D.counts`: IMU samples fused, pressures fused, IMU samples gated,
#: pressures gated, model failures; then where to resume (IMU index, pressure index) if the
#: step running now raises
N_IMU, N_BARO, GATED_IMU, GATED_BARO, MODEL_FAILURES, RESUME_IMU, RESUME_BARO = range(7)


class Buffers3D(NamedTuple):
    """The outputs of a run, filled in place."""
    xs: Array  # (n, N_X) nominal state after each IMU sample (NaN: none)
    ps: Array  # (n, b, b) the leading block of its error covariance
    ok: NDArray[np.bool_]  # (n,) an estimate after that IMU sample
    nis_imu: Array  # (n,) NIS of each fused IMU sample, in order
    nis_baro: Array  # (m,) NIS of each fused pressure, in order
    counts: NDArray[np.int64]  # (7,) the slots N_IMU .. RESUME_BARO above


class Resume(NamedTuple):
    """Where the compiled loop starts: a ready state at time ``t``."""
    i: int  # first IMU sample to fuse
    j: int  # first pressure to fuse
    t: float  # time of the state, s


@jit
def _finite(x: Array, P: Array) -> bool:
    """Every element of x and P finite (without temporaries)."""
    acc = 0.0
    for v in x:
        acc += v * 0.0
    for i in range(P.shape[0]):
        for j in range(P.shape[1]):
            acc += P[i, j] * 0.0
    return acc == 0.0


@jit_nogil  # the offline run computes its baseline in another thread meanwhile (offline.py)
def _loop(m: FilterModel, f: Constants3D, s: Samples3D, out: Buffers3D, x: Array, P: Array,
          start: Resume) -> tuple[int, int]:
    """Samples start.i.. (IMU) and start.j.. (barometer) from the ready state (x, P) at start.t;
    stops after a non-finite state (returns the indices to resume at)."""
    t_imu, t_baro, counts = s.t_imu, s.t_baro, out.counts
    n, nb = t_imu.size, t_baro.size
    Q = np.zeros((x.size - 1, x.size - 1))
    R = np.zeros((6, 6))
    z = np.empty(6)
    imu = ukf.Measurement(z, R, f.gate_imu)
    t = start.t
    j = start.j
    for i in range(start.i, n):
        while j < nb and t_baro[j] <= t_imu[i]:
            counts[RESUME_IMU], counts[RESUME_BARO] = i, j + 1
            baro = ukf.Measurement(np.array([s.pressure[j]]), np.array([[s.baro_var[j]]]), f.gate_baro)
            nis, good = ukf.baro_step(m, f.ut, x, P, t_baro[j] - t, baro)
            out.nis_baro[counts[N_BARO]] = nis
            counts[N_BARO] += 1
            counts[GATED_BARO] += 0 if good else 1
            j += 1
            if not _finite(x, P):
                return i, j
        dt = t_imu[i] - t
        if not dt > 0.0:
            continue
        for k in range(Q.shape[0]):
            Q[k, k] = f.qd[k] * dt
        for k in range(3):
            R[k, k] = s.accel_var[i] + f.model_var
            R[3 + k, 3 + k] = s.gyro_var[i]
            z[k] = s.accel[i, k]
            z[3 + k] = s.gyro[i, k]
        counts[RESUME_IMU], counts[RESUME_BARO] = i + 1, j
        status, nis, good = ukf.imu_step(m, f.ut, x, P, Q, dt, imu)
        t = t_imu[i]
        out.nis_imu[counts[N_IMU]] = nis
        counts[N_IMU] += 1
        counts[GATED_IMU] += 0 if good else 1
        counts[MODEL_FAILURES] += 0 if status == 0 else 1
        if not _finite(x, P):
            return i + 1, j
        out.xs[i] = x
        ps = out.ps[i]
        for a in range(ps.shape[0]):
            for b in range(ps.shape[1]):
                ps[a, b] = P[a, b]
        out.ok[i] = True
    return n, j


def run_compiled(est: Estimator3D, t_imu: Array, accel: Array, gyro: Array, accel_var: float | Array,
                 gyro_var: float | Array, t_baro: Array, pressure: Array, baro_var: float | Array, *,
                 cov_block: int = N_E) -> Run3D:
    """As :func:`run_arrays` (same estimates), the sample loop compiled; initialisations (and
    resets) in Python."""
    if est.reference:
        raise ValueError("run_compiled: the reference path runs through run_arrays")
    n, m, b = t_imu.size, t_baro.size, _block(cov_block)
    av, gv, bv = (np.ascontiguousarray(_as_var(v, k)) for v, k in ((accel_var, n), (gyro_var, n), (baro_var, m)))
    xs = np.empty((n, N_X))  # rows without an estimate (ok False) are dropped
    ps = np.empty((n, b, b))
    ok = np.zeros(n, dtype=bool)
    nis_imu, nis_baro = np.full(n, math.nan), np.full(m, math.nan)
    counts = np.zeros(RESUME_BARO + 1, dtype=np.int64)
    out = Buffers3D(xs, ps, ok, nis_imu, nis_baro, counts)
    qd = np.ascontiguousarray(np.diag(est.cfg.process_noise(1.0)))
    f = Constants3D(est.ut, qd, float(est.cfg.accel_model_std**2), float(est.gate_imu), float(est.gate_baro))
    # contiguous float64 arrays: one compiled signature of the loop for every caller (a strided
    # column of a bag's table would compile another)
    t_imu, t_baro, pressure = (np.ascontiguousarray(a, dtype=float) for a in (t_imu, t_baro, pressure))
    accel, gyro = np.ascontiguousarray(accel, dtype=float), np.ascontiguousarray(gyro, dtype=float)
    samples = Samples3D(t_imu, accel, gyro, av, gv, t_baro, pressure, bv)
    i = j = 0
    while i < n:
        while not est.ready and i < n:  # the Python path until the filter is initialised
            while j < m and t_baro[j] <= t_imu[i]:
                est.baro(float(t_baro[j]), float(pressure[j]), float(bv[j]))
                j += 1
            if est.imu(float(t_imu[i]), accel[i], gyro[i], float(av[i]), float(gv[i])) and est.ready:
                xs[i], ps[i], ok[i] = est.x, est.P[:b, :b], True
            i += 1
        if i >= n:
            break
        try:
            i, j = _loop(est.model, f, samples, out, est.x, est.P, Resume(i, j, float(est.t)))
        except NUMERICAL_FAILURES:  # the step at the resume slots raised: as run_arrays, reset after it
            i, j = int(counts[RESUME_IMU]), int(counts[RESUME_BARO])
            _failed(est)
            continue
        if i < n or not (np.all(np.isfinite(est.x)) and np.all(np.isfinite(est.P))):
            est.counts.resets += 1
            est.t = math.nan
    c = est.counts
    c.imu += int(counts[N_IMU])
    c.baro += int(counts[N_BARO])
    c.gated["imu"] += int(counts[GATED_IMU])
    c.gated["baro"] += int(counts[GATED_BARO])
    c.model_failures += int(counts[MODEL_FAILURES])
    nis = {"imu": np.concatenate([np.asarray(est.nis["imu"], dtype=float), nis_imu[:counts[N_IMU]]]),
           "baro": np.concatenate([np.asarray(est.nis["baro"], dtype=float), nis_baro[:counts[N_BARO]]])}
    if ok.all():  # no copy of the (n, b, b) covariances
        return Run3D(t_imu.copy(), xs, ps, c, nis)
    return Run3D(t_imu[ok], xs[ok], ps[ok], c, nis)
