"""Compiled loop of the offline estimator: many ordinary samples in one call.

:func:`run_block` feeds samples ``start, start + 1, ...`` of a series (:mod:`.series`) through
:func:`.steps.one_sample`, the operations of the live filter's compiled step, and writes each
result into the output rows. It stops *before* the first sample that is not ordinary, leaving
the filter as it was before that sample, and returns its index; the caller
(:mod:`.stream`) gives that sample to the per-sample path, which handles it exactly as the live
filter does (counted refusal, stamp guard, reset, gating lockout, orientation, repair of a
non-finite output), then calls :func:`run_block` again. Not ordinary: a sample marked slow
(refused by the checks, or with an orientation), a stamp that is not after the previous one of
its stream, before the filter time or more than ``max_gap_s`` after it, any failure of the step
(status of :mod:`.steps`), a gating lockout, or a state or variance beyond 1e150.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..jit import jit
from ..kernel import OK
from .kernel import Array, IntArray, Tables
from .steps import ACCEPTED, GATED, one_sample

BoolArray = NDArray[np.bool_]
HUGE = 1e150  # a larger |state| or variance goes to the per-sample path (which checks outputs)
# state argument of run_block: filter time, last stamp of each stream (IMU, baro), repairs
S_T, S_LAST_IMU, S_LAST_BARO, S_REPAIRS = range(4)


@jit
def run_block(t: Tables, idx: IntArray, cst: Array, atm_lp: Array, wm: Array, wc: Array,
              lam: float, x: Array, P: Array, start: int, stop: int, kind: IntArray,
              stamps: Array, slow: BoolArray, count: IntArray, sensors: IntArray, z: Array,
              R: Array, qdiag: Array, max_step_s: float, max_gap_s: float, gates: Array,
              consecutive: IntArray, max_consecutive: int, limits: Array, state: Array,
              x_out: Array, sub: IntArray, pk_out: Array, pd_out: Array, nis_out: Array,
              outcome_out: IntArray, scratch: Array | None) -> tuple[Array, Array, int]:
    """Samples start.. of the series until ``stop`` or the first one that is not ordinary:
    (x, P, index of the first sample not processed).

    Per processed sample k: x_out[k] = x, pk_out[k] = P[sub][:, sub] row-major (``sub``: the
    indices of the covariance block kept, the five kinematic states first), pd_out[k] = diag(P), and by
    sensor code c nis_out[k, c], outcome_out[k, c] (steps outcome codes). ``state``
    (S_T, S_LAST_IMU, S_LAST_BARO, S_REPAIRS) and ``consecutive`` (gated in a row, by sensor
    code) are updated in place.
    """
    n = x.size
    thetas = np.zeros(2)
    for k in range(start, stop):
        ts = stamps[k]
        last = S_LAST_IMU + kind[k]
        ft = state[S_T]
        if slow[k] or not (ts > state[last] and ts >= ft and ts - ft <= max_gap_s):
            return x, P, k
        dt = ts - ft
        substeps = max(1, math.ceil(dt / max_step_s - 1e-9))
        xn, Pn, nis, outcome, status, _, repairs = one_sample(
            t, idx, cst, atm_lp, wm, wc, lam, x, P, dt, substeps, qdiag, sensors[k], count[k],
            z[k], R[k], thetas, gates, consecutive, max_consecutive, limits, scratch)
        if status != OK:
            return x, P, k
        for i in range(n):
            if not (abs(xn[i]) < HUGE and Pn[i, i] < HUGE):
                return x, P, k
        x, P = xn, Pn
        state[S_T] = ts
        state[last] = ts
        state[S_REPAIRS] += repairs
        for j in range(count[k]):
            c = sensors[k, j]
            outcome_out[k, c] = outcome[j]
            if outcome[j] == ACCEPTED:
                consecutive[c] = 0
                nis_out[k, c] = nis[j]
            elif outcome[j] == GATED:
                consecutive[c] += 1
                nis_out[k, c] = nis[j]
        for i in range(n):
            x_out[k, i] = x[i]
            pd_out[k, i] = P[i, i]
        m = sub.size
        for i in range(m):
            for j in range(m):
                pk_out[k, m * i + j] = P[sub[i], sub[j]]
    return x, P, stop
