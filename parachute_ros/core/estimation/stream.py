"""A whole series of samples through a :class:`.estimator.DescentEstimator`, fast.

:func:`run_series` gives the samples to the estimator in the series' order and returns one row
per sample (state, kinematic covariance, variances, NIS by sensor, flags). Ordinary samples go
through the compiled loop :func:`.blocks.run_block` in long runs, and the estimator's health
is brought up to date after each run exactly as the per-sample path would have counted them;
every other sample (before initialisation, refused, stamp trouble, failures, orientation) goes
through ``process_imu``/``process_baro``. Both give the same numbers (tests/test_stream.py);
with the reference backend (the test oracle) every sample takes the per-sample path. When a
sample changes the estimator's configuration (the noise calibrated at the release of a still
store), the measurement columns of the samples after it are computed again with it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation import blocks, steps
from parachute_ros.core.estimation.compiled import CompiledUKF
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.estimation.kernel import SENSOR_CODES
from parachute_ros.core.estimation.outputs import Estimate
from parachute_ros.core.estimation.sensors import SampleRejectedError, imu_measurements
from parachute_ros.core.estimation.series import MeasurementColumns, measurements
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.sensors.samples import ImuSample
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

Array = NDArray[np.float64]
SOURCES = {"imu": 0, "baro": 1, "init": 2, "still": 3}


@dataclass
class SeriesOutput:
    produced: NDArray[np.bool_]  # (K,) an estimate came out of sample k
    x: Array  # (K, n) state after sample k
    sub: NDArray[np.int64]  # (m,) state indices of the covariance block kept: KIN, then draws
    pk: Array  # (K, m * m) P[sub][:, sub] row-major
    pd: Array  # (K, n) diagonal of P
    nis: Array  # (K, 4) NIS by sensor code (kernel.SENSOR_CODES), NaN if none
    accepted: NDArray[np.bool_]  # (K,) every measurement of the sample passed the gate
    source: NDArray[np.int8]  # (K,) SOURCES


# states whose per-run value a synthetic bag records (``sensor_draws``): their covariance with the
# kinematic states is kept, so that ``offline.summarize`` can condition the NEES on the draws
BLOCK_DRAWS = ("gyro_scale", "baro_bias", "accel_bias_x")


def block_indices(layout: StateLayout) -> NDArray[np.int64]:
    """Indices of the kept covariance block: the five kinematic states, then BLOCK_DRAWS present,
    then wind_up if present (the descent rate's sigma needs its covariance with them)."""
    extra = [i for i in (layout.optional(n) for n in (*BLOCK_DRAWS, "wind_up")) if i is not None]
    return np.array([0, 1, 2, 3, 4, *extra], dtype=np.int64)


def _empty(k: int, n: int, sub: NDArray[np.int64]) -> SeriesOutput:
    return SeriesOutput(np.zeros(k, dtype=bool), np.full((k, n), np.nan), sub,
                        np.full((k, sub.size**2), np.nan),
                        np.full((k, n), np.nan), np.full((k, 4), np.nan), np.zeros(k, dtype=bool),
                        np.zeros(k, dtype=np.int8))


def run_series(est: DescentEstimator, series: SampleSeries, *,
               progress: Callable[[int], None] | None = None) -> SeriesOutput:
    k_total, n = len(series), est.layout.n
    out = _empty(k_total, n, block_indices(est.layout))
    if k_total == 0:
        return out
    mc, mc_cfg = measurements(series, est.frames, est.cfg), est.cfg
    slow = mc.slow | ((series.kind == IMU) & (not est.use_imu))
    slow |= (series.kind == BAROMETER) & (not est.use_baro)
    stamps = np.ascontiguousarray(series.t)
    spike = np.zeros(k_total, dtype=bool)  # pressure spikes: refused by the per-sample path
    if est.spikes.enabled and est.use_baro:
        rows = np.flatnonzero((series.kind == BAROMETER) & ~slow)
        spike[rows] = est.spikes.scan(stamps[rows], mc.z[rows, 0, 0])
        slow |= spike
    still = np.zeros(k_total, dtype=bool)  # the still state (still.py): the per-sample path
    still_p = np.full(k_total, np.nan)
    if est.still.enabled:
        imu_rows = np.where(series.kind == IMU, series.index, 0)
        baro_rows = np.where(series.kind == BAROMETER, series.index, 0)
        seen = _valid(est, series, mc.slow) & ~spike  # what process_imu / process_baro would pass on
        a, g, p = series.imu.accel, series.imu.gyro, series.baro.pressure_pa
        a, g = (a[imu_rows], g[imu_rows]) if a.shape[0] else (np.zeros((k_total, 3)),) * 2
        p = p[baro_rows] if p.size else np.zeros(k_total)
        still, still_p = est.still.scan(series.kind, stamps, a, g, p, seen)
        slow |= still
    backend = est.backend
    fused = isinstance(backend, CompiledUKF)  # the oracle takes the per-sample path
    outcome = np.zeros((k_total, 4), dtype=np.int64)
    i = 0
    while i < k_total:
        if fused and est.initialized and not slow[i]:
            assert isinstance(backend, CompiledUKF)
            if est.cfg is not mc_cfg:  # R of the samples from here on: the new noise
                mc, mc_cfg = measurements(series, est.frames, est.cfg), est.cfg
            j = _block(est, backend, series, mc, slow, stamps, i, out, outcome)
            if j > i:
                if progress is not None:
                    progress(j - i)
                i = j
                continue
        sample = series.sample(i)
        if spike[i]:
            est.refuse_spike()
            e = None
        elif isinstance(sample, ImuSample):
            with est.still.replaying(bool(still[i]), float(still_p[i]), est.still.bias_snapshots.get(i),
                                     est.still.release_snapshots.get(i)):
                e = est.process_imu(sample)  # the still verdicts: scanned above
        else:
            with est.spikes.suspended(), est.still.replaying(bool(still[i]), float(still_p[i]),
                                                             est.still.bias_snapshots.get(i),
                                                             est.still.release_snapshots.get(i)):
                e = est.process_baro(sample)
        if e is not None:
            _record(out, i, est, e)
        if progress is not None:
            progress(1)
        i += 1
    return out


def _valid(est: DescentEstimator, series: SampleSeries, slow: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Samples the per-sample checks pass (a slow IMU sample with an orientation is checked)."""
    imu = series.kind == IMU
    ok = ~slow & np.where(imu, est.use_imu, est.use_baro)
    if est.use_imu:
        for k in np.flatnonzero(slow & imu & (series.imu.orientation_cov[series.index, 0] != -1.0)):
            sample = series.sample(int(k))
            assert isinstance(sample, ImuSample)
            try:
                imu_measurements(sample, est.frames, est.cfg)
                ok[k] = True
            except SampleRejectedError:
                pass
    return np.asarray(ok, dtype=bool)


def _record(out: SeriesOutput, k: int, est: DescentEstimator, e: Estimate) -> None:
    x, P = est.backend.x, est.backend.P
    out.produced[k] = True
    out.x[k] = x
    out.pk[k] = P[np.ix_(out.sub, out.sub)].ravel()
    out.pd[k] = np.diag(P)
    for name, v in e.nis.items():
        out.nis[k, SENSOR_CODES[name]] = v
    out.accepted[k] = e.accepted
    out.source[k] = SOURCES[e.source]


def _block(est: DescentEstimator, backend: CompiledUKF, series: SampleSeries,
           mc: MeasurementColumns, slow: NDArray[np.bool_], stamps: Array, start: int,
           out: SeriesOutput, outcome: NDArray[np.int64]) -> int:
    """One compiled run from ``start``; the estimator's bookkeeping brought up to date."""
    state = np.array([est.t, est._last["imu"], est._last["baro"], 0.0])
    gate = est.gate()
    consecutive = gate.consecutive
    run = blocks.Run(series.kind, stamps, slow, mc.count, mc.sensors, mc.z, mc.R)
    rows = blocks.Rows(out.x, out.sub, out.pk, out.pd, out.nis, outcome)
    x, P, stop = blocks.run_block(backend.filter, gate, backend.x, backend.P, run, start,
                                  len(series), state, rows, backend.scratch)
    if stop == start:
        return start
    backend.x, backend.P = x, P
    est.t = float(state[blocks.S_T])
    est._last["imu"], est._last["baro"] = float(state[blocks.S_LAST_IMU]), float(
        state[blocks.S_LAST_BARO])
    h = est._health
    h.repairs += int(state[blocks.S_REPAIRS])
    h.last_stamp = float(stamps[stop - 1])
    kinds = series.kind[start:stop]
    for name, code in (("imu", IMU), ("baro", BAROMETER)):
        seen = int(np.count_nonzero(kinds == code))
        if seen:
            h.samples[name] += seen
            est._stamps.saw_ordinary(name)
    block_outcome = outcome[start:stop]
    for name, code in SENSOR_CODES.items():
        col = block_outcome[:, code]
        sh = h.sensors[name]
        accepted = int(np.count_nonzero(col == steps.ACCEPTED))
        gated = int(np.count_nonzero(col == steps.GATED))
        bad = int(np.count_nonzero(col == steps.NON_FINITE_INNOVATION))
        sh.accepted += accepted
        if gated:
            sh.rejected["gated"] += gated
        if bad:
            sh.rejected["non_finite_innovation"] += bad
        if accepted or gated:
            values = out.nis[start:stop, code]
            sh.nis.extend(values[(col == steps.ACCEPTED) | (col == steps.GATED)].tolist())
        sh.consecutive_gated = int(consecutive[code])
    out.produced[start:stop] = True
    measured = block_outcome != steps.NOT_REACHED
    out.accepted[start:stop] = np.all(~measured | (block_outcome == steps.ACCEPTED), axis=1)
    out.source[start:stop] = np.where(kinds == IMU, SOURCES["imu"], SOURCES["baro"])
    return stop
