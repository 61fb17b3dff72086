"""Compiled accelerations of one state: the apparent-mass (delta) loop and its entry points.

:func:`accel` is :func:`.dynamics.accelerations` for one state, built from the pieces in
:mod:`.kernel`: same secant iteration of g(delta) = delta_implied(delta) - delta from the same
warm start, same convergence test ``|g| <= tolerance (1 + |delta|)`` within ``max_iterations``,
same Brent bracketing fallback where the secant iteration fails (a transcription of SciPy's
``brentq``), and the same failures (reported here as status codes).

:func:`accelerations` is the Python entry point with the signature of
:func:`.dynamics.accelerations` (broadcast arrays in, :class:`.dynamics.Accelerations` out) and
raises the same exceptions; the estimator and the tests may call either.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from parachute_ros.core.errors import ConfigError, ConvergenceError
from parachute_ros.core.jit import jit
from parachute_ros.core.model.dynamics import Accelerations, ModelParams
from parachute_ros.core.model.kernel import (
    _RTOL_BRENT,
    ALTITUDE_RANGE,
    MAXIT,
    N_OUT,
    NO_CONVERGENCE,
    NO_FIXED_POINT,
    OK,
    TOL,
    VARIABLE,
    ZC,
    Canopy,
    KernelData,
    Motion,
    Planar,
    coefficients,
    density,
    forces,
    implied_delta,
    pack,
    solve_linear,
)

Array = NDArray[np.float64]


class Frozen(NamedTuple):
    """What the apparent-mass residual g(delta) of one state holds fixed."""
    rho: float  # air density at the canopy point, kg/m^3
    u: float  # velocity of O along body x, m/s
    w: float  # velocity of O along body z, m/s
    q: float  # pitch rate, rad/s
    alpha: float  # canopy angle of attack, rad
    fx: float  # external force along body x, N
    fz: float  # external force along body z, N
    mo: float  # external pitching moment about O, N m


class States(NamedTuple):
    """States of :func:`accelerations_many`: 1-d arrays of one length, one state per element."""
    th: Array  # pitch, rad
    u: Array  # velocity of O along body x, m/s
    w: Array  # velocity of O along body z, m/s
    q: Array  # pitch rate, rad/s
    h: Array  # altitude of O, m MSL
    uc_lag: Array  # canopy-point velocity along x for the canopy force (when lagged), m/s
    wc_lag: Array  # canopy-point velocity along z (when lagged), m/s
    guess: Array  # warm start of the delta loop
    rho: Array  # air density, kg/m^3 (NaN: the standard atmosphere at the canopy point)


@jit
def _residual(d: KernelData, s: Frozen, delta: float) -> float:
    k11, k33 = coefficients(d, delta, s.alpha)
    ud, wd, qd = solve_linear(d.prm, s.rho, k11, k33, s.u, s.w, s.q, s.fx, s.fz, s.mo)
    return implied_delta(d.prm, s.u, s.w, s.q, ud, wd, qd) - delta


@jit
def _brent_root(d: KernelData, s: Frozen, xa: float, xb: float, xtol: float,
                maxiter: int) -> tuple[float, bool]:
    """Brent's method on the delta residual of ``s`` in [xa, xb], a transcription of SciPy's brentq.c.

    Returns (root, ok); ok is False when [xa, xb] has no sign change or maxiter is exhausted.
    """
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _residual(d, s, xpre)
    fcur = _residual(d, s, xcur)
    if fpre == 0.0:
        return xpre, True
    if fcur == 0.0:
        return xcur, True
    if not (fpre * fcur < 0.0):
        return xcur, False
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + _RTOL_BRENT * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur, True
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre, scur = sbis, sbis
        else:
            spre, scur = sbis, sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = _residual(d, s, xcur)
    return xcur, False


@jit
def accel(d: KernelData, x: Planar, c: Canopy, guess: float, out: Array) -> int:
    """Accelerations of state ``x`` into ``out`` (layout N_OUT); returns a status code.

    The density is taken at the canopy point x.h - z_c cos(theta) unless c.rho (kg/m^3) is
    finite; with c.lag the canopy force uses (c.uc, c.wc). ``guess``: warm start of the delta loop.
    """
    prm = d.prm
    th, u, w, q, h = x
    rho = c.rho
    if not math.isfinite(rho):
        rho = density(d.atm_h, d.atm_lr, h - prm[ZC] * math.cos(th))
        if not math.isfinite(rho):
            return ALTITUDE_RANGE
    uc, wc = (c.uc, c.wc) if c.lag else (u + q * prm[ZC], w)
    fx, fz, mo = forces(d, rho, Motion(math.sin(th), math.cos(th), u, w, q, uc, wc))
    alpha = math.atan2(u + q * prm[ZC], w)
    out[3] = alpha
    iterations = 1
    if prm[VARIABLE] == 0.0:
        delta = 0.0
    else:
        tol = prm[TOL]
        d0 = guess
        k11, k33 = coefficients(d, d0, alpha)
        ud, wd, qd = solve_linear(prm, rho, k11, k33, u, w, q, fx, fz, mo)
        g0 = implied_delta(prm, u, w, q, ud, wd, qd) - d0
        d1 = d0 + g0
        converged = abs(g0) <= tol * (1.0 + abs(d1))
        while not converged and iterations < int(prm[MAXIT]):
            iterations += 1
            k11, k33 = coefficients(d, d1, alpha)
            ud, wd, qd = solve_linear(prm, rho, k11, k33, u, w, q, fx, fz, mo)
            g1 = implied_delta(prm, u, w, q, ud, wd, qd) - d1
            denom = g1 - g0
            step = -g1 * (d1 - d0) / denom if abs(denom) > 1e-300 else g1
            d0, g0 = d1, g1
            d1 = d1 + step
            converged = abs(g1) <= tol * (1.0 + abs(d1))
        delta = d1
        if not converged or not math.isfinite(delta):
            # Brent on a wide bracket, as dynamics._bracket_fallback (k is clamped to the
            # table, so the implied delta is bounded and the residual changes sign)
            frozen = Frozen(rho, u, w, q, alpha, fx, fz, mo)
            r0 = _residual(d, frozen, 0.0)
            if not math.isfinite(r0):
                return NO_CONVERGENCE
            bound = 1.0 + abs(r0) * 4.0 + 10.0
            delta, ok = _brent_root(d, frozen, -bound, bound, tol, 200)
            if not ok:
                return NO_CONVERGENCE
            if abs(_residual(d, frozen, delta)) > 1e3 * tol * (1 + abs(delta)):
                return NO_FIXED_POINT
    k11, k33 = coefficients(d, delta, alpha)
    ud, wd, qd = solve_linear(prm, rho, k11, k33, u, w, q, fx, fz, mo)
    out[0], out[1], out[2] = ud, wd, qd
    out[4] = implied_delta(prm, u, w, q, ud, wd, qd) if prm[VARIABLE] == 0.0 else delta
    out[5], out[6], out[7] = k11, k33, float(iterations)
    return OK


@jit
def accelerations_many(d: KernelData, s: States, lag: bool) -> tuple[Array, int, int]:
    """:func:`accel` for each state of ``s`` (``lag``: the canopy force from s.uc_lag, s.wc_lag);
    (rows (n, N_OUT), status, failing index)."""
    n = s.th.size
    out = np.empty((n, N_OUT))
    for i in range(n):
        status = accel(d, Planar(s.th[i], s.u[i], s.w[i], s.q[i], s.h[i]),
                       Canopy(lag, s.uc_lag[i], s.wc_lag[i], s.rho[i]), s.guess[i], out[i])
        if status != OK:
            return out, status, i
    return out, OK, -1


def failure_message(status: int, th: float, u: float, w: float, q: float, h: float,
                    zc: float, max_iterations: int, tolerance: float) -> str:
    """The message of the exception the NumPy path raises for the same failure."""
    alpha = math.degrees(math.atan2(u + q * zc, w))
    if status == NO_FIXED_POINT:
        return (f"apparent-mass loop has no fixed point at u={u:.4g} m/s, w={w:.4g} m/s, "
                f"alpha={alpha:.2f} deg (the k(delta) table is discontinuous there)")
    if status == NO_CONVERGENCE:
        return (f"apparent-mass loop did not converge at u={u:.4g} m/s, w={w:.4g} m/s, "
                f"q={q:.4g} rad/s, alpha={alpha:.2f} deg within {max_iterations} iterations "
                f"(tolerance {tolerance:g}), and bracketing failed")
    h_c = h - zc * math.cos(th)
    return f"density: altitude {h_c:.1f} m is outside the standard-atmosphere range"


def raise_for_status(status: int, d: KernelData, th: float, u: float, w: float, q: float,
                     h: float) -> None:
    """Raise what :func:`.dynamics.accelerations` raises for this failure (nothing for OK)."""
    if status == OK:
        return
    msg = failure_message(status, th, u, w, q, h, float(d.prm[ZC]), int(d.prm[MAXIT]),
                          float(d.prm[TOL]))
    if status == ALTITUDE_RANGE:
        raise ConfigError(msg)
    raise ConvergenceError(msg)


def accelerations(
    p: ModelParams | KernelData,
    theta: ArrayLike,
    u: ArrayLike,
    w: ArrayLike,
    q: ArrayLike,
    altitude_m: ArrayLike,
    *,
    aero_velocity: tuple[ArrayLike, ArrayLike] | None = None,
    delta_guess: ArrayLike = 0.0,
    rho: ArrayLike | None = None,
) -> Accelerations:
    """:func:`.dynamics.accelerations` evaluated element by element with the compiled kernel.

    Same arguments (broadcast against each other; angles rad, velocities m/s, altitude m MSL,
    density kg/m^3), same result and exceptions. ``iterations`` is the maximum over elements.
    """
    d = pack(p) if isinstance(p, ModelParams) else p
    lag = aero_velocity is not None
    uc, wc = aero_velocity if aero_velocity is not None else (0.0, 0.0)
    r = np.nan if rho is None else rho
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                   (theta, u, w, q, altitude_m, uc, wc, delta_guess, r)))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a.ravel()) for a in arrays]
    out, status, i = accelerations_many(d, States(*flat), lag)
    if status != OK:
        raise_for_status(status, d, *(float(flat[k][i]) for k in range(5)))
    cols = [out[:, k].reshape(shape) for k in range(N_OUT - 1)]
    iterations = int(out[:, N_OUT - 1].max()) if out.shape[0] else 1
    return Accelerations(cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6], iterations)
