"""Compiled UKF algebra and whole filter steps (numba, cached; plain Python without numba).

The operations of the unscented filter and of the estimator's step, as scalar loops over the
sigma points (the test oracle :mod:`.reference` does the same with filterpy):

* sigma points of Van der Merwe (filterpy ``MerweScaledSigmaPoints``): X_0 = x,
  X_k = x + U_k, X_(n+k) = x - U_k, U the Cholesky factor of (lambda + n) P;
* unscented transform (x = sum Wm X, P = sum Wc (X - x)(X - x)^T + Q);
* innovation of one measurement from fresh sigma points: S, S^-1, cross covariance against the
  prior mean, NIS; the gyro model (q + gyro bias) is linear, so its unscented transform is the
  Kalman filter's H P H^T (the same numbers to rounding) and is computed as such; with the
  consider state gyro_scale it is (1 + gyro_scale) q + gyro bias, through the sigma points;
* commit x += K y, P -= K S K^T with K = Pxz S^-1; a consider state (gyro_scale) then gets its
  value and variance back (Schmidt-Kalman: no gain for it, the cross covariances updated);
* conditioning after every step: finite test, symmetrisation, Cholesky test, eigenvalue
  clipping when it fails (floor: ``L_FLOOR`` times the largest eigenvalue, at least ``L_FLOOR``),
  then the range test of the state (speed, altitude).

:func:`one_sample` runs a whole sample (prediction to its stamp, then each of its measurements
with the gate) in one call: the Python-to-numba call costs about as much as a measurement
update, so the live filter makes one call per sample, and the offline loop
(:func:`.blocks.run_block`) calls it for each sample of a run. Failures come back as status codes
(below and :mod:`..kernel`); per measurement an outcome code tells the caller what to record.
The model and the weights travel as one :class:`Filter`, the gate as one :class:`Gate`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from parachute_ros.core.estimation.kernel import (
    ACCEL,
    GYRO,
    I_GSCALE,
    I_GYRO,
    Array,
    IntArray,
    Tables,
    inline,
    measure_rows,
    propagate_rows,
)
from parachute_ros.core.jit import jit
from parachute_ros.core.model.kernel import OK

NOT_PD = 10  # Cholesky factorisation of (lambda + n) P failed (reset numerical_failure)
NON_FINITE = 11  # a state or covariance entry is NaN or infinite (reset non_finite_state)
OUT_OF_RANGE = 12  # speed or altitude beyond the limits (reset state_out_of_range)
LOCKOUT = 13  # too many gated measurements of one sensor in a row (reset gating_lockout_*)
# outcome of one measurement of one_sample
NOT_REACHED, ACCEPTED, GATED, NON_FINITE_INNOVATION = range(4)
# Gate.limits: speed, altitude range, eigenvalue floor of the P repair, largest stamp gap
L_VMAX, L_HMIN, L_HMAX, L_FLOOR, L_MAXGAP = range(5)


class Filter(NamedTuple):
    """The compiled filter: model tables and indices (:func:`.kernel.pack_filter`), the
    sigma-point weights and lambda, Q per second of prediction (diagonal) and the largest
    substep of the prediction, s."""

    t: Tables
    idx: IntArray
    cst: Array
    atm_lp: Array
    wm: Array
    wc: Array
    lam: float
    qdiag: Array
    max_step_s: float


class Measurements(NamedTuple):
    """The measurements of one sample: ``n`` of them; measurement k of sensor code
    ``sensors[k]`` with ``z[k, :m]`` and ``R[k, :m, :m]`` (m = 2 for the accelerometer, else 1)
    and, for the orientation, the measured pitch ``thetas[k]``, rad."""

    sensors: IntArray
    n: int
    z: Array
    R: Array
    thetas: Array


class Gate(NamedTuple):
    """The gate of a step: NIS bound by sensor code, gated measurements in a row so far by sensor
    code (updated by the offline loop), the lockout count, and ``limits`` (L_* above)."""

    gates: Array
    consecutive: IntArray
    max_consecutive: int
    limits: Array


@inline
def substeps(f: Filter, dt: float) -> int:
    """Equal RK4 substeps of a prediction over dt."""
    return max(1, math.ceil(dt / f.max_step_s - 1e-9))


@inline
def _cholesky(A: Array, c: float, L: Array) -> bool:
    """Lower Cholesky factor of c A into ``L`` (zeros above the diagonal on entry); False when
    the factorisation fails (a pivot not > 0, NaN included)."""
    n = A.shape[0]
    for j in range(n):
        s = c * A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = c * A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@inline
def _sigma_points(x: Array, P: Array, lam: float) -> tuple[Array, int]:
    """(2n+1, n) Merwe sigma points; status NOT_PD when (lambda + n) P has no Cholesky factor."""
    n = x.size
    L = np.zeros((n, n))
    sig = np.empty((2 * n + 1, n))
    if not _cholesky(P, lam + n, L):
        return sig, NOT_PD
    sig[0] = x
    for k in range(n):  # row k of the upper factor U = L^T is column k of L
        for i in range(n):
            sig[k + 1, i] = x[i] + L[i, k]
            sig[n + k + 1, i] = x[i] - L[i, k]
    return sig, OK


@inline
def _unscented_transform(sig: Array, wm: Array, wc: Array, cov: Array) -> Array:
    """Weighted mean of the rows of ``sig``; their weighted covariance is added to ``cov``."""
    rows, n = sig.shape
    mean = np.zeros(n)
    for r in range(rows):
        for i in range(n):
            mean[i] += wm[r] * sig[r, i]
    dev = np.empty(n)
    for r in range(rows):
        for i in range(n):
            dev[i] = sig[r, i] - mean[i]
        for i in range(n):
            a = wc[r] * dev[i]
            for j in range(n):
                cov[i, j] += a * dev[j]
    return mean


@inline
def _predict(f: Filter, x: Array, P: Array, cov: Array, dt: float, scratch: Array | None
             ) -> tuple[Array, int, int]:
    """Sigma points, RK4 of each, unscented transform into ``cov`` (holding Q on entry):
    (mean, status, failing sigma row or -1)."""
    sig, status = _sigma_points(x, P, f.lam)
    if status != OK:
        return x, status, -1
    moved = np.empty_like(sig)
    status, row = propagate_rows(f.t, f.idx, f.cst, sig, dt, substeps(f, dt), moved, scratch)
    if status != OK:
        return x, status, row
    return _unscented_transform(moved, f.wm, f.wc, cov), OK, -1


@inline
def _innovate(f: Filter, x: Array, P: Array, sensor: int, z: Array, R: Array,
              theta_measured: float, scratch: Array | None
              ) -> tuple[Array, Array, Array, Array, float, int]:
    """(y, S, S^-1, Pxz, NIS, status) of one measurement from fresh sigma points of (x, P)."""
    idx = f.idx
    m, n = z.size, x.size
    y, S, SI, Pxz = np.empty(m), np.empty((m, m)), np.empty((m, m)), np.zeros((n, m))
    if sensor == GYRO and idx[I_GSCALE] < 0:  # linear: h(x) = q + gyro bias, H P H^T exactly
        ig = idx[I_GYRO]
        S[0, 0] = P[4, 4] + P[4, ig] + P[ig, 4] + P[ig, ig] + R[0, 0]
        for i in range(n):
            Pxz[i, 0] = P[i, 4] + P[i, ig]
        y[0] = z[0] - (x[4] + x[ig])
        SI[0, 0] = 1.0 / S[0, 0]
        return y, S, SI, Pxz, y[0] * SI[0, 0] * y[0], OK
    sig, status = _sigma_points(x, P, f.lam)
    if status != OK:
        return y, S, SI, Pxz, math.nan, status
    rows = sig.shape[0]
    zs = np.empty((rows, m))
    status = measure_rows(f.t, idx, f.cst, f.atm_lp, sensor, sig, theta_measured, zs, scratch)
    if status != OK:
        return y, S, SI, Pxz, math.nan, status
    S[:, :] = R
    wc = f.wc
    zp = _unscented_transform(zs, f.wm, wc, S)
    if m == 1:
        SI[0, 0] = 1.0 / S[0, 0]
    else:  # 2 x 2
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        SI[0, 0], SI[1, 1] = S[1, 1] / det, S[0, 0] / det
        SI[0, 1], SI[1, 0] = -S[0, 1] / det, -S[1, 0] / det
    for r in range(rows):
        for i in range(n):
            a = wc[r] * (sig[r, i] - x[i])
            for j in range(m):
                Pxz[i, j] += a * (zs[r, j] - zp[j])
    for j in range(m):
        y[j] = z[j] - zp[j]
    nis = 0.0
    for i in range(m):
        for j in range(m):
            nis += y[i] * SI[i, j] * y[j]
    return y, S, SI, Pxz, nis, OK


@inline
def _commit(x: Array, P: Array, y: Array, S: Array, SI: Array, Pxz: Array) -> None:
    """x += K y and P -= K S K^T (in place) with K = Pxz S^-1 (m is 1 or 2: loops)."""
    n, m = Pxz.shape
    K = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            for k in range(m):
                K[i, j] += Pxz[i, k] * SI[k, j]
    KS = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            for k in range(m):
                KS[i, j] += K[i, k] * S[k, j]
    for i in range(n):
        for k in range(m):
            x[i] += K[i, k] * y[k]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(m):
                acc += KS[i, k] * K[j, k]
            P[i, j] -= acc


@inline
def _condition(x: Array, P: Array, limits: Array) -> tuple[int, int]:
    """Finite test, symmetrisation (in place), eigenvalue repair when the Cholesky test fails,
    range test of speed and altitude: (status, repaired 0/1)."""
    n = x.size
    for i in range(n):
        if not math.isfinite(x[i]):
            return NON_FINITE, 0
        for j in range(n):
            if not math.isfinite(P[i, j]):
                return NON_FINITE, 0
    for i in range(n):
        for j in range(i + 1, n):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j], P[j, i] = v, v
    repaired = 0
    if not _cholesky(P, 1.0, np.zeros_like(P)):
        repaired = 1
        w, v = np.linalg.eigh(P)
        floor = limits[L_FLOOR]
        lo = max(floor, floor * np.max(np.abs(w)))
        Pr = (v * np.maximum(w, lo)) @ v.T
        for i in range(n):
            for j in range(n):
                P[i, j] = 0.5 * (Pr[i, j] + Pr[j, i])
    if (math.hypot(x[2], x[3]) > limits[L_VMAX]
            or not limits[L_HMIN] <= x[0] <= limits[L_HMAX]):
        return OUT_OF_RANGE, repaired
    return OK, repaired


@jit  # not inlined: compiled once, called by the live filter and by blocks.run_block (offline)
def one_sample(f: Filter, gate: Gate, x: Array, P: Array, dt: float, meas: Measurements,
               scratch: Array | None) -> tuple[Array, Array, Array, IntArray, int, int, int]:
    """One sample on copies of (x, P): predict over dt (if > 0) with Q = diag(f.qdiag) dt,
    condition, then for each measurement of ``meas`` innovate, gate (NIS <=
    ``gate.gates[sensor]``), commit if accepted, condition. ``scratch``: see :func:`.kernel.body_accelerations`.

    Returns (x, P, nis, outcome, status, stage, repairs): ``outcome[k]`` one of NOT_REACHED,
    ACCEPTED, GATED, NON_FINITE_INNOVATION; ``stage`` -1 for the prediction, else the index of
    the measurement at which a failing ``status`` happened (LOCKOUT when the measurement was
    gated and ``gate.consecutive + 1`` reached ``gate.max_consecutive``). (x, P) are as far as
    the step got.
    """
    xn, Pn = x.copy(), P.copy()
    count, z, R = meas.n, meas.z, meas.R
    nis = np.full(count, math.nan)
    outcome = np.zeros(count, dtype=np.int64)
    repairs = 0
    limits, idx = gate.limits, f.idx
    if dt > 0.0:
        cov = np.zeros_like(P)
        for i in range(x.size):
            cov[i, i] = f.qdiag[i] * dt
        mean, status, _ = _predict(f, xn, Pn, cov, dt, scratch)
        if status != OK:
            return xn, Pn, nis, outcome, status, -1, repairs
        xn, Pn = mean, cov
        status, rep = _condition(xn, Pn, limits)
        repairs += rep
        if status != OK:
            return xn, Pn, nis, outcome, status, -1, repairs
    for k in range(count):
        sensor = meas.sensors[k]
        m = 2 if sensor == ACCEL else 1
        y, S, SI, Pxz, v, status = _innovate(f, xn, Pn, sensor, z[k, :m].copy(),
                                            R[k, :m, :m].copy(), meas.thetas[k], scratch)
        if status != OK:
            return xn, Pn, nis, outcome, status, k, repairs
        if math.isfinite(v):
            nis[k] = v
            ok = v >= 0.0 and v <= gate.gates[sensor]
            outcome[k] = ACCEPTED if ok else GATED
        else:
            ok = False
            outcome[k] = NON_FINITE_INNOVATION
        if ok:
            ic = idx[I_GSCALE]  # a consider (Schmidt) state keeps its value and variance
            xc, pcc = (xn[ic], Pn[ic, ic]) if ic >= 0 else (0.0, 0.0)
            _commit(xn, Pn, y, S, SI, Pxz)
            if ic >= 0:
                xn[ic], Pn[ic, ic] = xc, pcc
            status, rep = _condition(xn, Pn, limits)
            repairs += rep
            if status != OK:
                return xn, Pn, nis, outcome, status, k, repairs
        elif outcome[k] == GATED and gate.consecutive[sensor] + 1 >= gate.max_consecutive:
            return xn, Pn, nis, outcome, LOCKOUT, k, repairs
    return xn, Pn, nis, outcome, OK, -1, repairs
