"""Compiled loop of the offline estimator: many ordinary samples in one call.

:func:`run_block` feeds samples ``start, start + 1, ...`` of a series (:mod:`.series`) through
:func:`.steps.one_sample`, the live filter's step, writes each result into the output rows, and
stops *before* the first sample that is not ordinary (the filter as before it), returning its
index; :mod:`.stream` gives that sample to the per-sample path of the live filter. Not ordinary:
a sample marked slow (refused by the checks, or with an orientation), a stamp not after the
previous one of its stream, before the filter time or more than ``max_gap_s`` after it, a failed
step, a gating lockout, or a state or variance beyond 1e150.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.kernel import Array, IntArray
from parachute_ros.core.estimation.steps import ACCEPTED, GATED, L_MAXGAP, Filter, Gate, Measurements, one_sample
from parachute_ros.core.jit import jit_nogil
from parachute_ros.core.model.kernel import OK

BoolArray = NDArray[np.bool_]
HUGE = 1e150  # a larger |state| or variance goes to the per-sample path (which checks outputs)
# state argument of run_block: filter time, last stamp of each stream (IMU, baro), repairs
S_T, S_LAST_IMU, S_LAST_BARO, S_REPAIRS = range(4)


class Run(NamedTuple):
    """The samples of a series as columns (:mod:`.series`): stream (0 IMU, 1 baro), stamp s,
    ``slow`` (to the per-sample path), and per sample its measurements (counts, sensor codes,
    z (k, 2, 2) and R (k, 2, 2, 2) as :func:`.steps.one_sample` takes them)."""

    kind: IntArray
    stamps: Array
    slow: BoolArray
    counts: IntArray
    sensors: IntArray
    z: Array
    R: Array


class Rows(NamedTuple):
    """Output rows by sample: x, the kept covariance block row-major (``sub``: its state indices,
    the five kinematic states first), diag(P), and by sensor code the NIS and the outcome."""

    x: Array
    sub: IntArray
    pk: Array
    pd: Array
    nis: Array
    outcome: IntArray


@jit_nogil  # identification runs filters in threads (identification/pool.py)
def run_block(f: Filter, gate: Gate, x: Array, P: Array, run: Run, start: int, stop: int,
              state: Array, rows: Rows, scratch: Array | None) -> tuple[Array, Array, int]:
    """Samples start.. of ``run`` until ``stop`` or the first one that is not ordinary:
    (x, P, index of the first sample not processed), each through :func:`.steps.one_sample`.

    Per processed sample k its rows are written (:class:`Rows`); ``state`` (S_T, S_LAST_IMU,
    S_LAST_BARO, S_REPAIRS) and ``gate.consecutive`` are updated in place.
    """
    n = x.size
    thetas = np.zeros(2)
    max_gap_s = gate.limits[L_MAXGAP]
    for k in range(start, stop):
        ts = run.stamps[k]
        last = S_LAST_IMU + run.kind[k]
        ft = state[S_T]
        if run.slow[k] or not (ts > state[last] and ts >= ft and ts - ft <= max_gap_s):
            return x, P, k
        meas = Measurements(run.sensors[k], run.counts[k], run.z[k], run.R[k], thetas)
        xn, Pn, nis, outcome, status, _, repairs = one_sample(f, gate, x, P, ts - ft, meas, scratch)
        if status != OK:
            return x, P, k
        for i in range(n):
            if not (abs(xn[i]) < HUGE and Pn[i, i] < HUGE):
                return x, P, k
        x, P = xn, Pn
        state[S_T] = ts
        state[last] = ts
        state[S_REPAIRS] += repairs
        for j in range(run.counts[k]):
            c = run.sensors[k, j]
            rows.outcome[k, c] = outcome[j]
            if outcome[j] == ACCEPTED:
                gate.consecutive[c] = 0
                rows.nis[k, c] = nis[j]
            elif outcome[j] == GATED:
                gate.consecutive[c] += 1
                rows.nis[k, c] = nis[j]
        for i in range(n):
            rows.x[k, i] = x[i]
            rows.pd[k, i] = P[i, i]
        m = rows.sub.size
        for i in range(m):
            for j in range(m):
                rows.pk[k, m * i + j] = P[rows.sub[i], rows.sub[j]]
    return x, P, stop
