"""Scalar (per state) kernel of the equations of motion, compiled with numba when available.

It holds the pieces of the equations of :mod:`.dynamics` (docs/model.md §2-§3) for one
state in plain float arithmetic: standard-atmosphere density, gravity, canopy normal/tangential
force from the PCHIP tables, optional store drag, the linear 3x3 solve, the implied acceleration
modulus and the apparent-mass coefficients (constant, or the bicubic k tables). The delta loop
built from them is in :mod:`.fastpath`; the tests check both paths agree to 1e-10 on random
states.

Parameters travel as :class:`KernelData` (flat float arrays, see :func:`pack`) so that one
compiled function serves every system. Compiled code reports errors as status codes (numba
cannot raise the package's exceptions); :func:`.fastpath.raise_for_status` turns them into the
same exceptions as the NumPy path.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.jit import jit
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import TableApparentMass
from parachute_ros.core.model.dynamics import ModelParams

Array = NDArray[np.float64]

# status codes
OK = 0
NO_CONVERGENCE = 1  # secant iteration and Brent bracketing both failed
NO_FIXED_POINT = 2  # Brent found a sign change but no fixed point (discontinuous table)
ALTITUDE_RANGE = 3  # canopy altitude outside the standard-atmosphere table

# indices into KernelData.prm
M, IYY, ZS, ZC, ZA, ZSTORE, VOL, IFR, DIAM, AREA, GRAV, CDS, K55 = range(13)
GRAVITY, AERO, VARIABLE, K11C, K33C, TOL, MAXIT = range(13, 20)
N_PRM = 20
# layout of the output row of accelerations_many
N_OUT = 8  # u_dot, w_dot, q_dot, alpha, delta, k11, k33, iterations
_RTOL_BRENT = 4.0 * float(np.finfo(float).eps)  # scipy.optimize.brentq default rtol


class KernelData(NamedTuple):
    prm: Array  # scalar parameters, indices above
    cn_x: Array  # CN breakpoints, rad
    cn_c: Array  # CN PCHIP coefficients (4, n - 1)
    ct_x: Array
    ct_c: Array
    kd: Array  # |delta| grid of the k tables
    ka: Array  # |alpha| grid, rad
    k11p: Array  # bicubic patches (nd - 1, na - 1, 4, 4)
    k33p: Array
    atm_h: Array  # standard-atmosphere altitude grid, m
    atm_lr: Array  # log density on that grid


class Motion(NamedTuple):
    """One pitch-plane state's motion, as the external forces see it."""
    sn: float  # sin(theta), theta the pitch
    cs: float  # cos(theta)
    u: float  # velocity of O along body x, m/s
    w: float  # velocity of O along body z, m/s
    q: float  # pitch rate, rad/s
    uc: float  # velocity of the canopy point used for the canopy force (current or lagged), body x, m/s
    wc: float  # the same along body z, m/s


class Planar(NamedTuple):
    """One pitch-plane state of the accelerations."""
    th: float  # pitch, rad
    u: float  # velocity of O along body x, m/s
    w: float  # velocity of O along body z, m/s
    q: float  # pitch rate, rad/s
    h: float  # altitude of O, m MSL


class Canopy(NamedTuple):
    """What the canopy force of :func:`.fastpath.accel` is evaluated with."""
    lag: bool  # the canopy force from (uc, wc) below (lagged) instead of the current canopy-point velocity
    uc: float  # lagged canopy-point velocity along body x, m/s (with lag)
    wc: float  # the same along body z, m/s
    rho: float  # air density, kg/m^3; NaN: the standard atmosphere at the canopy point


def pack(p: ModelParams) -> KernelData:
    """Flatten :class:`ModelParams` into arrays for the compiled kernel."""
    am = p.am
    prm = np.zeros(N_PRM)
    prm[:13] = (p.m, p.Iyy, p.z_s, p.z_c, p.z_a, p.z_store, p.Vol, p.If_per_rho, p.D, p.A, p.g,
                p.store_cds, p.k55)
    prm[GRAVITY], prm[AERO] = float(p.gravity), float(p.aero)
    prm[TOL], prm[MAXIT] = am.tolerance, float(am.max_iterations)
    if isinstance(am, TableApparentMass):
        t11, t33 = am.k11_table, am.k33_table
        prm[VARIABLE] = 1.0
        kd, ka, k11p, k33p = t11.x, t11.y, t11.patches, t33.patches
    else:
        prm[K11C], prm[K33C] = am.k11, am.k33
        kd, ka, k11p, k33p = np.zeros(2), np.zeros(2), np.zeros((1, 1, 4, 4)), np.zeros((1, 1, 4, 4))
    atm_h, atm_lr, _ = atmosphere._grid()
    f = np.ascontiguousarray
    return KernelData(prm, f(p.cn.x), f(p.cn.coefficients), f(p.ct.x), f(p.ct.coefficients),
                      f(kd), f(ka), f(k11p), f(k33p), atm_h, atm_lr)


@jit
def _cell(x: Array, v: float) -> int:
    """Index i of the interval [x_i, x_i+1] holding v (already clamped), as np.searchsorted - 1."""
    i = int(np.searchsorted(x, v, side="right")) - 1
    return min(max(i, 0), x.size - 2)


@jit
def _clamp(v: float, lo: float, hi: float) -> float:
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@jit
def pchip(x: Array, c: Array, v: float) -> float:
    """Value of a :class:`.tables.CoefficientTable` (held constant outside the breakpoints)."""
    xv = _clamp(v, x[0], x[-1])
    i = _cell(x, xv)
    t = xv - x[i]
    return float(((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i])


@jit
def bicubic(x: Array, y: Array, patches: Array, xq: float, yq: float) -> float:
    """Value of a :class:`.tables.GridTable2D` (query clamped into the grid)."""
    xv = _clamp(xq, x[0], x[-1])
    yv = _clamp(yq, y[0], y[-1])
    i, j = _cell(x, xv), _cell(y, yv)
    tx, ty = xv - x[i], yv - y[j]
    c = patches[i, j]
    px = (tx**3, tx**2, tx, 1.0)
    py = (ty**3, ty**2, ty, 1.0)
    out = 0.0
    for a in range(4):  # the order of tables.evaluate_patches
        row = c[a, 0] * py[0] + c[a, 1] * py[1] + c[a, 2] * py[2] + c[a, 3] * py[3]
        out += row * px[a]
    return float(out)


@jit
def density(atm_h: Array, atm_lr: Array, h: float) -> float:
    """Standard-atmosphere density (kg/m^3) at altitude h (m MSL), as atmosphere.density; NaN
    outside the table."""
    if not (atm_h[0] <= h <= atm_h[-1]):
        return math.nan
    # the table is on a uniform grid (atmosphere._grid): index from the spacing, checked, with
    # the binary search (np.searchsorted's answer) when the check fails
    j = min(int((h - atm_h[0]) / (atm_h[1] - atm_h[0])), atm_h.size - 1)
    if j > 0 and atm_h[j] > h:
        j -= 1
    elif j < atm_h.size - 1 and atm_h[j + 1] <= h:
        j += 1
    if atm_h[j] > h or (j < atm_h.size - 1 and atm_h[j + 1] <= h):
        j = int(np.searchsorted(atm_h, h, side="right")) - 1
    if j >= atm_h.size - 1:
        return math.exp(atm_lr[-1])
    if atm_h[j] == h:
        return math.exp(atm_lr[j])
    slope = (atm_lr[j + 1] - atm_lr[j]) / (atm_h[j + 1] - atm_h[j])
    return math.exp(slope * (h - atm_h[j]) + atm_lr[j])


@jit
def forces_of(prm: Array, cn_x: Array, cn_c: Array, ct_x: Array, ct_c: Array, rho: float,
              m: Motion) -> tuple[float, float, float]:
    """(F_x, F_z, M_O) as dynamics.external_forces, from the parameter and CN/CT table arrays
    one by one (the compiled UKF inlines this: taking the arrays out of a data tuple inside its
    RK4 loop costs more than the force evaluation), density rho (kg/m^3) and the motion ``m``."""
    sn, cs, u, w, q, uc, wc = m
    fx, fz, mo = 0.0, 0.0, 0.0
    if prm[GRAVITY] != 0.0:
        mg = prm[M] * prm[GRAV]
        fx = fx - mg * sn
        fz = fz + mg * cs
        mo = mo - mg * prm[ZS] * sn
    if prm[AERO] != 0.0:
        alpha = math.atan2(uc, wc)
        qa = 0.5 * rho * (uc * uc + wc * wc) * prm[AREA]
        n = qa * pchip(cn_x, cn_c, alpha)
        t = qa * pchip(ct_x, ct_c, alpha)
        fx = fx - n
        fz = fz - t
        mo = mo - prm[ZC] * n
        if prm[CDS] > 0.0:
            us = u + q * prm[ZSTORE]
            vs = math.hypot(us, w)
            k = 0.5 * rho * prm[CDS] * vs
            fx = fx - k * us
            fz = fz - k * w
            mo = mo - prm[ZSTORE] * k * us
    return fx, fz, mo


@jit
def forces(d: KernelData, rho: float, m: Motion) -> tuple[float, float, float]:
    """(F_x, F_z, M_O) as dynamics.external_forces (:func:`forces_of` of ``d``'s arrays)."""
    return forces_of(d.prm, d.cn_x, d.cn_c, d.ct_x, d.ct_c, rho, m)


@jit
def solve_linear(prm: Array, rho: float, k11: float, k33: float, u: float, w: float, q: float,
                 fx: float, fz: float, mo: float) -> tuple[float, float, float]:
    """(u_dot, w_dot, q_dot) from the mass matrix with apparent masses, as dynamics._solve_linear."""
    m = prm[M]
    a11 = k11 * rho * prm[VOL]
    a33 = k33 * rho * prm[VOL]
    a55 = prm[K55] * rho * prm[IFR]
    s = m * prm[ZS] + a11 * prm[ZA]
    i_o = prm[IYY] + m * prm[ZS] ** 2 + a11 * prm[ZA] ** 2 + a55
    rx = -(m + a33) * q * w + fx
    rz = (m + a11) * q * u + s * q * q + fz
    rm = -s * q * w - (a11 - a33) * u * w + mo
    m11 = m + a11
    det = m11 * i_o - s * s
    return (i_o * rx - s * rm) / det, rz / (m + a33), (m11 * rm - s * rx) / det


@jit
def implied_delta(prm: Array, u: float, w: float, q: float, ud: float, wd: float, qd: float) -> float:
    """Acceleration modulus dV/dt D / V^2 of the canopy point, as dynamics._delta."""
    uc = u + q * prm[ZC]
    v2 = max(uc * uc + w * w, 1e-12)
    vdot = (uc * (ud + qd * prm[ZC]) + w * wd) / math.sqrt(v2)
    return float(vdot * prm[DIAM] / v2)


@jit
def coefficients(d: KernelData, delta: float, alpha: float) -> tuple[float, float]:
    """(k11, k33) at (delta, alpha): constant, or the tables at (|delta|, |alpha|)."""
    if d.prm[VARIABLE] == 0.0:
        return float(d.prm[K11C]), float(d.prm[K33C])
    ad, aa = abs(delta), abs(alpha)
    return bicubic(d.kd, d.ka, d.k11p, ad, aa), bicubic(d.kd, d.ka, d.k33p, ad, aa)

