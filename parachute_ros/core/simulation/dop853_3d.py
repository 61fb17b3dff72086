"""Compiled DOP853 integration of the 3-D model with the time lag (method of steps).

The integrator is :func:`.dop853.integrate` (SciPy's DOP853 transcribed: same tableau, initial
step, error norm, step-size control, dense output, method of steps for the lag, ground and
tumbling events, status codes), its loop repeated here around the 3-D right-hand side
:func:`_rhs3`: numba cannot cache a compiled function that takes another compiled function as an
argument (measured with numba 0.68: every process recompiles it), so the loop cannot be shared
by passing the right-hand side in. The helpers (dense output, history, error norm) are shared.

The lag: the canopy force at t uses the canopy-point air velocity of the accepted history at
t - tau (the initial state before t0), expressed in the current body axes after undoing the
roll phi(t) - phi(t - tau) accumulated in between (:func:`.kernel3d.lagged_air_velocity`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.jit import jit
from parachute_ros.core.model.kernel import OK
from parachute_ros.core.model.kernel3d import (
    N_OUT3,
    N_WK,
    Kernel3D,
    accel3,
    derivatives,
    lagged_air_velocity,
    state_alpha,
)
from parachute_ros.core.simulation.dop853 import (
    _ERROR_EXPONENT,
    _MAX_FACTOR,
    _MIN_FACTOR,
    _SAFETY,
    GROUND,
    N_POWER,
    N_STAGES_ALL,
    NON_FINITE,
    STALLED,
    STEP_TOO_SMALL,
    TUMBLED,
    History,
    Run,
    Stops,
    Tableau,
    Tolerances,
    _error_norm,
    _finite,
    _grow,
    _grow2,
    _grow3,
    _norm,
    history_eval,
)

Array = NDArray[np.float64]


class Scratch3D(NamedTuple):
    """Work arrays of the 3-D right-hand side, reused over a run."""
    acc: Array  # (N_OUT3,) accelerations of the last evaluation (kernel3d.accel3 layout)
    lagged: Array  # (ny,) state at t - tau
    warm: Array  # (1,) delta of the last evaluation: the warm start of the next delta loop
    va: Array  # (3,) lagged canopy-point air velocity in the current body axes, m/s
    wk: Array  # (N_WK,) the kernel's scratch


@jit
def _rhs3(k3: Kernel3D, t: float, y: Array, dy: Array, tau: float, hist: History, sc: Scratch3D) -> int:
    """dy/dt of the 3-D state (:mod:`.kernel3d` layout) at t (s), the canopy force lagged by tau
    (s) when tau > 0, from ``hist``; updates the delta warm start ``sc.warm[0]``."""
    lag = tau > 0.0
    acc, lagged, warm, va, wk = sc.acc, sc.lagged, sc.warm, sc.va, sc.wk
    if lag:
        history_eval(hist, t - tau, lagged)
        lagged_air_velocity(k3, t - tau, lagged, y[13], va, wk)
    status = accel3(k3, t, y, lag, va, warm[0], math.nan, acc, wk)
    if status != OK:
        return status
    warm[0] = acc[7]
    derivatives(y, acc, dy, wk)
    return OK


@jit
def integrate3(k3: Kernel3D, tab: Tableau, y0: Array, t0: float, t_end: float, tau: float,
               tol: Tolerances, stops: Stops) -> Run:
    """:func:`.dop853.integrate` for the 3-D state (the same loop, line for line, with
    :func:`_rhs3`): stops at the ground (h = y[2]) or with alpha_t above ``stops.alpha_max``."""
    rtol, atol, max_step, max_evals = tol
    use_ground, ground, alpha_max = stops
    ny = y0.size
    cap = int(2.0 * (t_end - t0) / max_step) + 16
    t_old, t_new = np.empty(cap), np.empty(cap)
    y_old, F = np.empty((cap, ny)), np.empty((cap, N_POWER, ny))
    n = 0
    K = np.empty((N_STAGES_ALL, ny))
    sc = Scratch3D(np.zeros(N_OUT3), np.empty(ny), np.zeros(1), np.zeros(3), np.zeros(N_WK))
    wk = sc.wk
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
        status = _rhs3(k3, t_s, ys, row, tau, hist, sc)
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
        if use_ground and y[2] <= ground:
            status = GROUND
            break
        if state_alpha(k3, t, y, wk) > alpha_max:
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
def evaluate3(k3: Kernel3D, hist: History, tau: float, ts: Array, ys: Array) -> tuple[Array, int, int]:
    """Accelerations (rows, layout N_OUT3) of the states ``ys`` at times ``ts`` (s) of a run, the
    canopy velocity lagged by tau (s) from its history; (rows, status, failing index)."""
    m = ts.size
    out = np.zeros((m, N_OUT3))
    lagged, va, wk = np.empty(hist.y0.size), np.zeros(3), np.zeros(N_WK)
    lag = tau > 0.0
    for j in range(m):
        if lag:
            history_eval(hist, ts[j] - tau, lagged)
            lagged_air_velocity(k3, ts[j] - tau, lagged, ys[j, 13], va, wk)
        status = accel3(k3, ts[j], ys[j], lag, va, 0.0, math.nan, out[j], wk)
        if status != OK:
            return out, status, j
    return out, OK, -1
