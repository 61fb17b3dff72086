"""Compiled DOP853 integration of the descent with the Polpitye time lag (method of steps).

A transcription of SciPy's ``scipy.integrate.DOP853`` (same Butcher tableau, taken from the SciPy
class at import, same initial-step selection, error norm, step-size controller and 7th-degree
dense output) driven by the compiled right-hand side of :mod:`.fastpath`, so that a whole descent
runs in compiled code. Semantics are those of the SciPy-driven loop in :mod:`.simulate`: the
canopy-point velocity at t - tau is read from the dense output of accepted steps (steps capped at
tau; before t0 the history is the initial state), the warm start of the delta loop is the delta
of the previous evaluation, a run stops at the first accepted step that reaches the ground or
(optionally) leaves the aerodynamic tables (the event time is then found on that step's dense
output), and every failure is reported with a status code instead of a partial result.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import DOP853

from parachute_ros.core.jit import jit
from parachute_ros.core.model.fastpath import accel
from parachute_ros.core.model.kernel import N_OUT, OK, ZC, Canopy, KernelData, Planar

Array = NDArray[np.float64]

# status codes beyond those of .kernel
GROUND = 10  # stopped at the ground
STEP_TOO_SMALL = 11  # the step-size controller went below the spacing of floats
NON_FINITE = 12  # an accepted step produced a non-finite state
TUMBLED = 13  # stopped: the canopy angle of attack exceeded alpha_max
STALLED = 14  # more right-hand-side evaluations than allowed (e.g. chattering at a discontinuity)
N_POWER = 7  # degree of the DOP853 dense-output polynomial
N_STAGES_ALL = 16  # 12 stages + FSAL stage + 3 dense-output stages
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk
_ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)


class Tableau(NamedTuple):
    A: Array  # (16, 16): 12 stages, row 12 = B (FSAL, C = 1), rows 13-15 the dense-output stages
    C: Array  # (16,)
    E3: Array  # (13,)
    E5: Array  # (13,)
    D: Array  # (4, 16) dense-output coefficients


def _tableau() -> Tableau:
    """SciPy's DOP853 coefficients, arranged as one extended tableau."""
    a = np.zeros((N_STAGES_ALL, N_STAGES_ALL))
    a[:12, :12] = DOP853.A
    a[12, :12] = DOP853.B
    a[13:, :] = DOP853.A_EXTRA
    c = np.concatenate([DOP853.C, [1.0], DOP853.C_EXTRA])
    f = np.ascontiguousarray
    return Tableau(f(a), f(c), f(DOP853.E3, dtype=float), f(DOP853.E5, dtype=float),
                   f(DOP853.D, dtype=float))


TABLEAU = _tableau()


class Tolerances(NamedTuple):
    """Step-size control of a run."""
    rtol: float  # relative tolerance of the local error
    atol: float  # absolute tolerance, in each state component's unit
    max_step: float  # largest step, s (at most the lag tau: the method of steps)
    max_evals: int  # right-hand-side evaluations after which the run gives up (STALLED)


class Stops(NamedTuple):
    """Events that end a run at an accepted step (the event time is then found on its dense output)."""
    use_ground: bool  # stop at the ground
    ground: float  # ground altitude of O, m MSL (with use_ground)
    alpha_max: float  # canopy angle of attack (|alpha|; alpha_t in 3-D) that ends the run, rad (inf: none)


class History(NamedTuple):
    """The accepted steps of a run (or of a run so far): its dense output, read by the lag."""
    t0: float  # start of the run, s; before it the history is y0
    y0: Array  # (ny,) initial state
    n: int  # accepted steps (the first n rows of the arrays)
    t_old: Array  # (>= n,) start of each accepted step, s
    t_new: Array  # (>= n,) end of each accepted step, s
    y_old: Array  # (>= n, ny) state at the start of each step
    F: Array  # (>= n, N_POWER, ny) dense-output coefficients


class Scratch(NamedTuple):
    """Work arrays of the right-hand side, reused over a run."""
    acc: Array  # (N_OUT,) accelerations of the last evaluation (fastpath.accel layout)
    lagged: Array  # (ny,) state at t - tau
    warm: Array  # (1,) delta of the last evaluation: the warm start of the next delta loop


class Run(NamedTuple):
    status: int
    n_steps: int
    t_old: Array  # (n,) start of each accepted step, s
    t_new: Array  # (n,) end of each accepted step, s
    y_old: Array  # (n, 6) state at the start of each step
    F: Array  # (n, 7, 6) dense-output coefficients
    nfev: int
    fail_t: float  # where a failing evaluation happened (NaN if none)
    fail_y: Array  # state of that evaluation


@jit
def dense_eval(t_old: float, t_new: float, y_old: Array, F: Array, t: float, out: Array) -> None:
    """SciPy's Dop853DenseOutput at time t into ``out``."""
    x = (t - t_old) / (t_new - t_old)
    for k in range(y_old.size):
        y = 0.0
        for i in range(N_POWER):
            y += F[N_POWER - 1 - i, k]
            y *= x if i % 2 == 0 else 1.0 - x
        out[k] = y + y_old[k]


def history(run: Run, t0: float, y0: Array) -> History:
    """The :class:`History` of a finished run that started at t0 (s) from y0."""
    return History(t0, y0, run.n_steps, run.t_old, run.t_new, run.y_old, run.F)


@jit
def history_eval(hist: History, t: float, out: Array) -> None:
    """State at time t (s) from the accepted steps (y0 for t <= t0 or before the first step)."""
    n = hist.n
    if t <= hist.t0 or n == 0:
        out[:] = hist.y0
        return
    i = min(int(np.searchsorted(hist.t_new[:n], t, side="left")), n - 1)
    dense_eval(hist.t_old[i], hist.t_new[i], hist.y_old[i], hist.F[i], t, out)


@jit
def sample(hist: History, ts: Array) -> Array:
    """History at each of ``ts`` (s; rows)."""
    out = np.empty((ts.size, hist.y0.size))
    for j in range(ts.size):
        history_eval(hist, ts[j], out[j])
    return out


@jit
def _rhs(d: KernelData, t: float, y: Array, dy: Array, tau: float, hist: History, sc: Scratch) -> int:
    """dy/dt of [x_E, h, theta, u, w, q] at t (s); the canopy force lagged by tau (s) when tau > 0,
    from ``hist``; updates the delta warm start ``sc.warm[0]``."""
    lag = tau > 0.0
    uc, wc = 0.0, 0.0
    acc, lagged, warm = sc.acc, sc.lagged, sc.warm
    if lag:
        history_eval(hist, t - tau, lagged)
        uc, wc = lagged[3] + lagged[5] * d.prm[ZC], lagged[4]
    th, u, w, q = y[2], y[3], y[4], y[5]
    status = accel(d, Planar(th, u, w, q, y[1]), Canopy(lag, uc, wc, math.nan), warm[0], acc)
    if status != OK:
        return status
    warm[0] = acc[4]
    dy[0] = u * math.cos(th) + w * math.sin(th)
    dy[1] = -(-u * math.sin(th) + w * math.cos(th))
    dy[2] = q
    dy[3], dy[4], dy[5] = acc[0], acc[1], acc[2]
    return OK


@jit
def _finite(x: Array) -> bool:
    for v in x:  # noqa: SIM110 - an explicit loop compiles to less code than np.all
        if not math.isfinite(v):
            return False
    return True


@jit
def _norm(x: Array) -> float:
    """scipy.integrate._ivp.common.norm: RMS norm."""
    acc = 0.0
    for v in x:
        acc += v * v
    return math.sqrt(acc / x.size)


@jit
def integrate(d: KernelData, tab: Tableau, y0: Array, t0: float, t_end: float, tau: float,
              tol: Tolerances, stops: Stops) -> Run:
    """Integrate from t0 to t_end (s), the canopy force lagged by tau (s); see the module
    docstring. Returns a :class:`Run`.

    Stops after the first accepted step that ends at or below ``stops.ground`` (m, when
    ``stops.use_ground``) or with |alpha| of the canopy point above ``stops.alpha_max`` (rad);
    gives up after ``tol.max_evals`` right-hand-side evaluations.

    Written as one loop over RK stages with a single right-hand-side call site (stage 0 of the
    first step and the initial-step probe are stages too), which keeps the compiled code small.
    """
    rtol, atol, max_step, max_evals = tol
    use_ground, ground, alpha_max = stops
    ny = y0.size
    cap = int(2.0 * (t_end - t0) / max_step) + 16
    t_old, t_new = np.empty(cap), np.empty(cap)
    y_old, F = np.empty((cap, ny)), np.empty((cap, N_POWER, ny))
    n = 0
    K = np.empty((N_STAGES_ALL, ny))
    sc = Scratch(np.zeros(N_OUT), np.empty(ny), np.zeros(1))
    ys, y, f1 = y0.copy(), y0.copy(), np.empty(ny)
    y_new = np.empty(ny)
    nfev, status, fail_t = 0, OK, math.nan
    t, h, h_abs, min_step, t_target = t0, 0.0, 0.0, 0.0, t0
    scale, nd1 = np.empty(ny), 0.0
    rejected = False
    hist = History(t0, y0, n, t_old, t_new, y_old, F)  # renewed after each accepted step
    # s = -2: f(t0, y0); s = -1: initial-step probe; 1..12: step stages (12 = y_new, FSAL);
    # 13..15: dense-output stages
    s = -2
    while True:
        if s == 0:
            # begin a step (RungeKutta._step_impl): clamp h_abs into [min_step, max_step]
            min_step = 10.0 * abs(math.nextafter(t, math.inf) - t)
            if h_abs > max_step:
                h_abs = max_step
            elif h_abs < min_step:
                h_abs = min_step
            rejected = False
            t_target = min(t + h_abs, t_end)
            h = t_target - t
            s = 1
        if s == -2:
            t_s = t0
        elif s == -1:
            t_s = t0 + h
        else:
            t_s = t + tab.C[s] * h
            for k in range(ny):
                acc_k = 0.0
                for j in range(s):
                    acc_k += K[j, k] * tab.A[s, j]
                ys[k] = y[k] + acc_k * h
        row = f1 if s == -1 else K[max(s, 0)]
        nfev += 1
        if nfev > max_evals:
            status, fail_t = STALLED, t
            break
        status = _rhs(d, t_s, ys, row, tau, hist, sc)
        if status != OK:
            fail_t = t_s
            break
        if s == -2:
            # initial step, scipy.integrate._ivp.common.select_initial_step (estimator order 7)
            scale = atol + np.abs(y) * rtol
            nd0, nd1 = _norm(y / scale), _norm(K[0] / scale)
            h = 1e-6 if (nd0 < 1e-5 or nd1 < 1e-5) else 0.01 * nd0 / nd1
            h = min(h, abs(t_end - t0))
            ys[:] = y + h * K[0]
            s = -1
            continue
        if s == -1:
            nd2 = _norm((f1 - K[0]) / scale) / h
            small = nd1 <= 1e-15 and nd2 <= 1e-15
            h1 = max(1e-6, h * 1e-3) if small else (0.01 / max(nd1, nd2)) ** (1.0 / 8.0)
            h_abs = min(100.0 * h, h1, abs(t_end - t0), max_step)
            s = 0  # begin the first step
            continue
        if s < 12:
            s += 1
            continue
        if s == 12:
            y_new[:] = ys
            err = _error_norm(tab, K, y, y_new, h, tol)
            if err < 1.0:
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err**_ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs = abs(h) * factor
                s = 13
                continue
            fac = _SAFETY * err**_ERROR_EXPONENT
            h_abs = abs(h) * (fac if fac > _MIN_FACTOR else _MIN_FACTOR)
            rejected = True
            if h_abs < min_step:
                status = STEP_TOO_SMALL
                fail_t = t
                break
            t_target = min(t + h_abs, t_end)
            h = t_target - t
            s = 1
            continue
        if s < 15:
            s += 1
            continue
        # s == 15: step accepted and its dense output complete
        if n == cap:
            cap *= 2
            t_old, t_new = _grow(t_old, cap), _grow(t_new, cap)
            y_old, F = _grow2(y_old, cap), _grow3(F, cap)
        for k in range(ny):
            dk = y_new[k] - y[k]
            F[n, 0, k] = dk
            F[n, 1, k] = h * K[0, k] - dk
            F[n, 2, k] = 2.0 * dk - h * (K[12, k] + K[0, k])
            for r in range(4):
                acc_k = 0.0
                for j in range(N_STAGES_ALL):
                    acc_k += tab.D[r, j] * K[j, k]
                F[n, 3 + r, k] = h * acc_k
        t_old[n], t_new[n] = t, t_target
        y_old[n] = y
        n += 1
        hist = History(t0, y0, n, t_old, t_new, y_old, F)
        t = t_target
        y[:] = y_new
        K[0] = K[12]
        if not _finite(y):
            status, fail_t = NON_FINITE, t
            break
        if use_ground and y[1] <= ground:
            status = GROUND
            break
        if abs(math.atan2(y[3] + y[5] * d.prm[ZC], y[4])) > alpha_max:
            status = TUMBLED
            break
        if t - t_end >= 0.0:
            break
        s = 0
    ys_fail = ys.copy() if status not in (OK, GROUND, TUMBLED) else np.full(ny, math.nan)
    if status in (NON_FINITE, STEP_TOO_SMALL, STALLED):
        ys_fail = y.copy()
    return Run(status, n, t_old[:n], t_new[:n], y_old[:n], F[:n], nfev, fail_t, ys_fail)


@jit
def _error_norm(tab: Tableau, K: Array, y: Array, y_new: Array, h: float, tol: Tolerances) -> float:
    """DOP853's combined 5th/3rd-order error norm (scipy DOP853._estimate_error_norm)."""
    rtol, atol = tol.rtol, tol.atol
    e5, e3 = 0.0, 0.0
    for k in range(y.size):
        sc = atol + max(abs(y[k]), abs(y_new[k])) * rtol
        s5, s3 = 0.0, 0.0
        for j in range(13):
            s5 += K[j, k] * tab.E5[j]
            s3 += K[j, k] * tab.E3[j]
        e5 += (s5 / sc) ** 2
        e3 += (s3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return float(abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * y.size))


@jit
def _grow(a: Array, cap: int) -> Array:
    out = np.empty(cap)
    out[: a.size] = a
    return out


@jit
def _grow2(a: Array, cap: int) -> Array:
    out = np.empty((cap, a.shape[1]))
    out[: a.shape[0]] = a
    return out


@jit
def _grow3(a: Array, cap: int) -> Array:
    out = np.empty((cap, a.shape[1], a.shape[2]))
    out[: a.shape[0]] = a
    return out
