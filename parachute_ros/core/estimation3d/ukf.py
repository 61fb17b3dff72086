"""Compiled USQUE (Crassidis & Markley 2003): the unscented filter on the attitude error's
generalized Rodrigues parameters, the rest of the state additive.

Sigma points (the scaled unscented transform of van der Merwe, the weights of filterpy's
``MerweScaledSigmaPoints``): e_0 = e_hat, e_{+-j} = e_hat +- column j of the lower Cholesky factor
of (n + lambda) P; each is turned into a nominal state about the current attitude q_hat
(:func:`.state.from_error`), propagated, and read back as error coordinates about the propagated
central point q_ref (:func:`.state.to_error`). After an update the attitude error estimate is
folded into the quaternion q = q_ref (x) dq(e_hat[0:3]) and reset to zero.

P is symmetrised after each step; when its Cholesky factorisation fails the eigenvalues are
clipped at ``floor`` times the largest (as :func:`..estimator.ukf.condition`), and the repair
is reported. The dynamics depend on the first N_DYN_E error components only: the sigma points of
columns j >= N_DYN_E (biases) have the mean's dynamic part, so they are propagated once (the
result is the same as propagating each; the reference path does, tests/test_estimator3d.py).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.model import (
    N_WORK,
    FilterModel,
    baro_pressure,
    decay_baro_offset,
    freeze_apparent_mass,
    imu_add_bias,
    imu_rows,
    propagate_rows,
)
from parachute_ros.core.estimation3d.state import IQ, N_DYN_E, N_DYN_X, N_E, N_X, from_error, to_error
from parachute_ros.core.jit import jit

Array = NDArray[np.float64]


class Unscented(NamedTuple):
    """The constants of every step: the scaled unscented transform and the covariance repair."""
    wm: Array  # (2 N_E + 1,) mean weights of the sigma points
    wc: Array  # (2 N_E + 1,) covariance weights
    lam: float  # lambda of the transform: the sigma points sit sqrt(N_E + lam) standard deviations out
    floor: float  # eigenvalue floor of the repair (condition), relative to the largest eigenvalue


class Sigmas(NamedTuple):
    """Sigma points of one step (scratch, filled by :func:`predict` or :func:`sigma_states`)."""
    X: Array  # (2 N_E + 1, N_X) nominal states
    E: Array  # (2 N_E + 1, N_E) their error coordinates about q_ref
    em: Array  # (N_E,) weighted mean of E (the predicted error estimate)
    q_ref: Array  # (4,) attitude quaternion the error coordinates refer to


class Measurement(NamedTuple):
    """One reading to fuse."""
    z: Array  # (nz,) the reading: accelerometer (m/s^2, 3) and gyro (rad/s, 3), or pressure (Pa, 1)
    R: Array  # (nz, nz) its noise covariance, the reading's units squared
    gate: float  # NIS gate (chi-square quantile); a larger NIS leaves the prediction; 0: no gate


def unscented(n: int, alpha: float, beta: float, kappa: float, floor: float) -> Unscented:
    """:class:`Unscented` of :func:`weights` and the repair floor."""
    wm, wc, lam = weights(n, alpha, beta, kappa)
    return Unscented(wm, wc, lam, floor)


@jit
def _sigmas() -> Sigmas:
    """Empty :class:`Sigmas` of the 3-D filter."""
    n_s = 2 * N_E + 1
    return Sigmas(np.empty((n_s, N_X)), np.empty((n_s, N_E)), np.empty(N_E), np.empty(4))


def weights(n: int, alpha: float, beta: float, kappa: float) -> tuple[Array, Array, float]:
    """(Wm, Wc, lambda) of the scaled unscented transform (filterpy's formulas)."""
    lam = alpha * alpha * (n + kappa) - n
    c = 0.5 / (n + lam)
    wm = np.full(2 * n + 1, c)
    wc = np.full(2 * n + 1, c)
    wm[0] = lam / (n + lam)
    wc[0] = lam / (n + lam) + (1.0 - alpha * alpha + beta)
    return wm, wc, lam


@jit
def cholesky_lower(a: Array, out: Array) -> bool:
    """Lower Cholesky factor of symmetric ``a`` into ``out``; False if not positive definite."""
    n = a.shape[0]
    out[:, :] = 0.0
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= out[j, k] * out[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        out[j, j] = d
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= out[i, k] * out[j, k]
            out[i, j] = t / d
    return True


@jit
def condition(P: Array, floor: float) -> bool:
    """Symmetrise P in place; clip its eigenvalues if it is not positive definite (True then).
    A non-finite P is left as it is (True): no eigen-decomposition exists (LAPACK's would fail
    and raise inside the compiled loop); the caller's finiteness check re-initialises the filter."""
    n = P.shape[0]
    acc = 0.0
    for i in range(n):
        acc += P[i, i] * 0.0
        for j in range(i + 1, n):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j], P[j, i] = v, v
            acc += v * 0.0
    if acc != 0.0:  # NaN or inf somewhere
        return True
    L = np.empty((n, n))
    if cholesky_lower(P, L):
        return False
    w, v = np.linalg.eigh(P)
    lo = max(floor, floor * np.max(np.abs(w)))
    Pr = (v * np.maximum(w, lo)) @ v.T
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (Pr[i, j] + Pr[j, i])
    return True


@jit
def sigma_states(x: Array, P: Array, lam: float, X: Array, E: Array) -> None:
    """Nominal sigma points X (2n+1, N_X) of (x, P) and their error coordinates E about x."""
    n = N_E
    L = np.empty((n, n))
    S = (n + lam) * P
    if not cholesky_lower(S, L):  # P was conditioned: only rounding can get here
        L[:, :] = np.linalg.cholesky(S)
    q_hat = x[IQ:IQ + 4].copy()
    e0 = np.empty(n)
    to_error(x, q_hat, e0)
    for i in range(2 * n + 1):
        for k in range(n):
            E[i, k] = e0[k]
        if i > 0:
            j, sgn = (i - 1, 1.0) if i <= n else (i - n - 1, -1.0)
            for k in range(n):
                E[i, k] += sgn * L[k, j]
        from_error(E[i], q_hat, X[i])


@jit
def _column(i: int) -> int:
    return i - 1 if i <= N_E else i - N_E - 1


@jit
def predict(m: FilterModel, ut: Unscented, x: Array, P: Array, Q: Array, dt: float, sp: Sigmas) -> int:
    """Propagate over dt (s): into ``sp`` the sigma points X (propagated), their error
    coordinates E about q_ref (the propagated central point), the predicted error mean em; the
    predicted covariance into P (in place, + Q). Returns 0 or a model status of a failed
    evaluation."""
    n = N_E
    X, E = sp.X, sp.E
    sigma_states(x, P, ut.lam, X, E)
    work, c = np.empty(N_WORK), np.empty((3, 3))
    # rows 0 (the mean) and 1..N_DYN_E, N_E + 1..N_E + N_DYN_E (the dynamic columns, both signs)
    status = propagate_rows(m, X, 0, N_DYN_E + 1, dt, work, c)
    s = propagate_rows(m, X, n + 1, n + 1 + N_DYN_E, dt, work, c)
    status = status if status != 0 else s
    for i in range(1, 2 * n + 1):
        if _column(i) >= N_DYN_E:
            for k in range(N_DYN_X):
                X[i, k] = X[0, k]
    for i in range(2 * n + 1):
        decay_baro_offset(m, X[i], dt)
    sp.q_ref[:] = X[0, IQ:IQ + 4]
    for i in range(2 * n + 1):
        to_error(X[i], sp.q_ref, E[i])
    _mean_cov(E, ut.wm, ut.wc, sp.em, P)
    for a in range(n):
        for b in range(n):
            P[a, b] += Q[a, b]
    return status


@jit
def _mean_cov(E: Array, wm: Array, wc: Array, em: Array, P: Array) -> None:
    """Weighted mean em and covariance P (overwritten) of the rows of E."""
    n_s, n = E.shape
    for k in range(n):
        acc = 0.0
        for i in range(n_s):
            acc += wm[i] * E[i, k]
        em[k] = acc
    D = np.empty((n_s, n))
    for i in range(n_s):
        for k in range(n):
            D[i, k] = E[i, k] - em[k]
    # P[a, b] = sum_i (wc_i D_ia) D_ib, summed over i in order; the inner loop runs along row i
    for a in range(n):
        for b in range(a, n):
            P[a, b] = 0.0
    for i in range(n_s):
        w = wc[i]
        for a in range(n):
            da = w * D[i, a]
            for b in range(a, n):
                P[a, b] += da * D[i, b]
    for a in range(n):
        for b in range(a + 1, n):
            P[b, a] = P[a, b]


@jit
def update(ut: Unscented, x: Array, P: Array, sp: Sigmas, Z: Array, meas: Measurement) -> tuple[float, bool]:
    """Fuse ``meas`` with the sigma-point predictions Z (rows: the readings of sp's points); the
    new nominal state into x, covariance into P. Returns (NIS, accepted); a NIS above the gate
    (if > 0) leaves the prediction (em, P) as the estimate."""
    wm, wc, E, em = ut.wm, ut.wc, sp.E, sp.em
    z, R, gate = meas.z, meas.R, meas.gate
    n_s, nz, n = Z.shape[0], z.size, E.shape[1]
    zm = np.empty(nz)
    S = np.empty((nz, nz))
    _mean_cov(Z, wm, wc, zm, S)
    S += R
    Pxz = np.zeros((n, nz))
    for i in range(n_s):
        w = wc[i]
        for a in range(n):
            da = w * (E[i, a] - em[a])
            for b in range(nz):
                Pxz[a, b] += da * (Z[i, b] - zm[b])
    y = z - zm
    Si = np.linalg.inv(S)
    nis = float(y @ Si @ y)
    ok = math.isfinite(nis) and not (gate > 0.0 and nis > gate)
    e = em.copy()
    if ok:
        K = Pxz @ Si
        e += K @ y
        P -= K @ S @ K.T
    condition(P, ut.floor)
    from_error(e, sp.q_ref, x)
    return nis, ok


@jit
def imu_step(m: FilterModel, ut: Unscented, x: Array, P: Array, Q: Array, dt: float,
             meas: Measurement) -> tuple[int, float, bool]:
    """Predict over dt (s, Q its process noise) then fuse one IMU sample ``meas`` (z =
    accelerometer (3), gyro (3) in the IMU's axes)."""
    n_s = 2 * N_E + 1
    sp = _sigmas()
    s0 = freeze_apparent_mass(m, x)
    status = predict(m, ut, x, P, Q, dt, sp)
    status = status if status != 0 else s0
    X = sp.X
    Z = np.empty((n_s, 6))
    work, c = np.empty(N_WORK), np.empty((3, 3))
    s = imu_rows(m, X, Z, 0, N_DYN_E + 1, work, c)
    status = status if status != 0 else s
    s = imu_rows(m, X, Z, N_E + 1, N_E + 1 + N_DYN_E, work, c)
    status = status if status != 0 else s
    for i in range(1, n_s):
        if _column(i) >= N_DYN_E:
            Z[i, :] = Z[0]
    for i in range(n_s):
        imu_add_bias(X[i], Z[i])
    nis, ok = update(ut, x, P, sp, Z, meas)
    return status, nis, ok


@jit
def baro_step(m: FilterModel, ut: Unscented, x: Array, P: Array, dt: float,
              meas: Measurement) -> tuple[float, bool]:
    """Fuse one pressure ``meas`` (z: (1,) Pa, R: (1, 1) Pa^2) taken dt (s) after the state's time."""
    n_s = 2 * N_E + 1
    sp = _sigmas()
    X, E = sp.X, sp.E
    sigma_states(x, P, ut.lam, X, E)
    sp.q_ref[:] = x[IQ:IQ + 4]
    em = sp.em
    em[:] = 0.0
    for i in range(n_s):
        em += ut.wm[i] * E[i]
    Z = np.empty((n_s, 1))
    c = np.empty((3, 3))
    for i in range(n_s):
        Z[i, 0] = baro_pressure(m, X[i], dt, c)
    return update(ut, x, P, sp, Z, meas)
