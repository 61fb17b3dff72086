"""Compiled scalar kernel of the axisymmetric 3-D equations of motion (docs/model.md §10).

State of one evaluation (SI, angles rad), the layout of :mod:`.dop853_3d`::

    y = [x_E, y_E, h, q0, q1, q2, q3, u, v, w, p, q, r, phi]

x_E, y_E: position of the origin O in the earth frame E (x east, y south, z down), h: altitude of
O (m MSL); (q0, q1, q2, q3): unit quaternion (scalar first) of the body axes B in E (normalised
where it is used); (u, v, w): velocity of O over the ground in B; (p, q, r): body rates; phi: roll
angle of B against a non-rolling frame (phi' = r), used by the time lag.

Body axes as in the planar model: z along the symmetry axis from canopy to store, x and y
transverse. Momenta about O (Kirchhoff), physical part with the ground velocity, apparent-mass
part with the air-relative velocity v_r = v - C^T w_E (wind w_E in E, C the rotation B -> E):

    P = P_b + P_a,  P_b = m (v + omega x r_s),  P_a = A_T (v_r + omega x r_a)
    H = H_b + H_a,  H_b = J_O omega + m r_s x v,  H_a = a_11 r_a x (v_r + omega x r_a) + a55 (p, q, 0)
    M nu' = [F - omega x P + A_T c';  M_O - omega x H - v x P_b - v_r x P_a + a11 z_a (-c'_y, c'_x, 0)]

with A_T = diag(a11, a11, a33), c = C^T w_E and c' = -omega x c + C^T w_E' its rate in B. The
mass matrix M splits into the (u, q) and (v, p) planes ([[m + a11, +-S], [+-S, I_O]]), w
(m + a33) and r (I_zz), with S and I_O those of the planar model. Forces: gravity on the physical
mass; the canopy normal force q_bar A CN(alpha_t) against the cross-flow direction in the plane
of alpha_t and the tangential force q_bar A CT(alpha_t) along -z, at the centre of pressure;
optional store drag; optional roll damping -C_lp rho V A D^2 r / 4. The apparent-mass loop in
delta (acceleration modulus of the canopy point relative to the air) is the planar one (secant
iteration from the warm start, Brent fallback, same tolerance and status codes).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.jit import jit
from parachute_ros.core.model.kernel import (
    _RTOL_BRENT,
    AERO,
    ALTITUDE_RANGE,
    AREA,
    CDS,
    DIAM,
    GRAV,
    GRAVITY,
    IFR,
    IYY,
    K55,
    MAXIT,
    NO_CONVERGENCE,
    NO_FIXED_POINT,
    OK,
    TOL,
    VARIABLE,
    VOL,
    ZA,
    ZC,
    ZS,
    ZSTORE,
    KernelData,
    M,
    coefficients,
    density,
    pchip,
)
from parachute_ros.core.model.wind import wind_eval

Array = NDArray[np.float64]

N_Y = 14  # state size
IZZ, CLP = 0, 1  # indices into Kernel3D.p3
N_P3 = 2
# output row of accel3d: 0-5 (u', v', w', p', q', r'), then alpha_t, delta, k11, k33,
# iterations, canopy air speed, wind in E (3)
N_OUT3 = 15
# scratch array of one evaluation (caller-allocated, so that the kernel allocates nothing):
# the rotation B -> E (row-major), the wind and its rate in E, the air velocities and the
# context frozen during the apparent-mass loop
R0 = 0  # 9 entries, c[i, j] = wk[R0 + 3 i + j]
W0 = 9  # wind (3) and its rate (3) in E
(C_U, C_V, C_W, C_P, C_Q, C_R, C_UR, C_VR, C_WR, C_CDX, C_CDY, C_CDZ,
 C_FX, C_FY, C_FZ, C_MX, C_MY, C_MZ, C_ALPHA, C_RHO) = range(15, 35)  # ground and air velocity, c'
C_VC = 35  # canopy-point air velocity (3)
C_VA = 38  # canopy-point air velocity used for the force (3)
C_CB = 41  # body-axis wind c (3)
N_WK = 44


class Kernel3D(NamedTuple):
    d: KernelData  # the planar kernel's parameters and tables (one model)
    p3: Array  # (N_P3,) I_zz (kg m^2), C_lp
    w_steady: Array  # (3,) steady wind in E, m/s
    w_x: Array  # turbulence spline breakpoints, s
    w_c: Array  # (3, 4, n - 1) turbulence spline coefficients


@jit
def rotation(y: Array, wk: Array) -> None:
    """Rotation matrix B -> E of the normalised quaternion y[3:7] into wk[R0:R0 + 9]."""
    q0, q1, q2, q3 = y[3], y[4], y[5], y[6]
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    wk[R0 + 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    wk[R0 + 1] = 2.0 * (q1 * q2 - q0 * q3)
    wk[R0 + 2] = 2.0 * (q1 * q3 + q0 * q2)
    wk[R0 + 3] = 2.0 * (q1 * q2 + q0 * q3)
    wk[R0 + 4] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    wk[R0 + 5] = 2.0 * (q2 * q3 - q0 * q1)
    wk[R0 + 6] = 2.0 * (q1 * q3 - q0 * q2)
    wk[R0 + 7] = 2.0 * (q2 * q3 + q0 * q1)
    wk[R0 + 8] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)


@jit
def air_velocity(k: Kernel3D, t: float, y: Array, wk: Array) -> None:
    """Wind (wk[W0:W0 + 6]), body-axis wind c (wk[C_CB:]), its rate c' = -omega x c + C^T w_E'
    (wk[C_CDX:]), air velocity of O (wk[C_UR:]) and of the canopy point (wk[C_VC:]) at time t,
    with the rotation of ``y`` already in wk."""
    wind_eval(k.w_steady, k.w_x, k.w_c, t, wk[W0:W0 + 6])
    zc = k.d.prm[ZC]
    p, q, r = y[10], y[11], y[12]
    for i in range(3):
        wk[C_CB + i] = wk[R0 + i] * wk[W0] + wk[R0 + 3 + i] * wk[W0 + 1] + wk[R0 + 6 + i] * wk[W0 + 2]
        wk[C_CDX + i] = wk[R0 + i] * wk[W0 + 3] + wk[R0 + 3 + i] * wk[W0 + 4] + wk[R0 + 6 + i] * wk[W0 + 5]
    cx, cy, cz = wk[C_CB], wk[C_CB + 1], wk[C_CB + 2]
    wk[C_CDX] -= q * cz - r * cy
    wk[C_CDY] -= r * cx - p * cz
    wk[C_CDZ] -= p * cy - q * cx
    wk[C_UR], wk[C_VR], wk[C_WR] = y[7] - cx, y[8] - cy, y[9] - cz
    wk[C_VC], wk[C_VC + 1], wk[C_VC + 2] = wk[C_UR] + q * zc, wk[C_VR] - p * zc, wk[C_WR]


@jit
def total_alpha(vx: float, vy: float, vz: float) -> float:
    """Total angle of attack alpha_t in [0, pi] of an air-relative velocity in B (rad)."""
    return math.atan2(math.hypot(vx, vy), vz)


@jit
def forces3(prm: Array, p3: Array, cn_x: Array, cn_c: Array, ct_x: Array, ct_c: Array,
            ctx: Array) -> None:
    """Gravity, canopy force (air velocity ctx[C_VA:] of the canopy point in B), store drag and
    roll damping into ctx[C_FX:C_MZ + 1] (N, N m about O, body axes)."""
    rho = ctx[C_RHO]
    fx, fy, fz, mx, my, mz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if prm[GRAVITY] != 0.0:
        mg = prm[M] * prm[GRAV]
        fx, fy, fz = mg * ctx[R0 + 6], mg * ctx[R0 + 7], mg * ctx[R0 + 8]
        mx, my = -prm[ZS] * fy, prm[ZS] * fx
    if prm[AERO] != 0.0:
        vx, vy, vz = ctx[C_VA], ctx[C_VA + 1], ctx[C_VA + 2]
        perp = math.hypot(vx, vy)
        alpha = math.atan2(perp, vz)
        qa = 0.5 * rho * (vx * vx + vy * vy + vz * vz) * prm[AREA]
        n = qa * pchip(cn_x, cn_c, alpha)
        t = qa * pchip(ct_x, ct_c, alpha)
        nx, ny = (n * vx / perp, n * vy / perp) if perp > 0.0 else (0.0, 0.0)
        fx, fy, fz = fx - nx, fy - ny, fz - t
        mx, my = mx + prm[ZC] * ny, my - prm[ZC] * nx
        if prm[CDS] > 0.0:
            zst = prm[ZSTORE]
            sx, sy, sz = ctx[C_UR] + ctx[C_Q] * zst, ctx[C_VR] - ctx[C_P] * zst, ctx[C_WR]
            kd = 0.5 * rho * prm[CDS] * math.sqrt(sx * sx + sy * sy + sz * sz)
            fx, fy, fz = fx - kd * sx, fy - kd * sy, fz - kd * sz
            mx, my = mx + zst * kd * sy, my - zst * kd * sx
        if p3[CLP] > 0.0:
            zc = prm[ZC]
            ux, uy, uz = ctx[C_UR] + ctx[C_Q] * zc, ctx[C_VR] - ctx[C_P] * zc, ctx[C_WR]
            speed = math.sqrt(ux * ux + uy * uy + uz * uz)
            mz = mz - 0.25 * p3[CLP] * rho * speed * prm[AREA] * prm[DIAM] ** 2 * ctx[C_R]
    ctx[C_FX], ctx[C_FY], ctx[C_FZ] = fx, fy, fz
    ctx[C_MX], ctx[C_MY], ctx[C_MZ] = mx, my, mz


@jit
def solve3(prm: Array, p3: Array, ctx: Array, k11: float, k33: float, acc: Array) -> None:
    """(u', v', w', p', q', r') into acc[0:6] from the momenta with apparent masses k11, k33."""
    rho, m, zs, za = ctx[C_RHO], prm[M], prm[ZS], prm[ZA]
    a11 = k11 * rho * prm[VOL]
    a33 = k33 * rho * prm[VOL]
    a55 = prm[K55] * rho * prm[IFR]
    ib = prm[IYY] + m * zs * zs
    u, v, w, p, q, r = ctx[C_U], ctx[C_V], ctx[C_W], ctx[C_P], ctx[C_Q], ctx[C_R]
    ur, vr, wr = ctx[C_UR], ctx[C_VR], ctx[C_WR]
    cdx, cdy, cdz = ctx[C_CDX], ctx[C_CDY], ctx[C_CDZ]
    pbx, pby, pbz = m * (u + q * zs), m * (v - p * zs), m * w
    pax, pay, paz = a11 * (ur + q * za), a11 * (vr - p * za), a33 * wr
    px, py, pz = pbx + pax, pby + pay, pbz + paz
    hx = ib * p - m * zs * v - a11 * za * (vr - p * za) + a55 * p
    hy = ib * q + m * zs * u + a11 * za * (ur + q * za) + a55 * q
    hz = p3[IZZ] * r
    rfx = ctx[C_FX] - (q * pz - r * py) + a11 * cdx
    rfy = ctx[C_FY] - (r * px - p * pz) + a11 * cdy
    rfz = ctx[C_FZ] - (p * py - q * px) + a33 * cdz
    rmx = (ctx[C_MX] - (q * hz - r * hy) - (v * pbz - w * pby) - (vr * paz - wr * pay)
           - a11 * za * cdy)
    rmy = (ctx[C_MY] - (r * hx - p * hz) - (w * pbx - u * pbz) - (wr * pax - ur * paz)
           + a11 * za * cdx)
    rmz = ctx[C_MZ] - (p * hy - q * hx) - (u * pby - v * pbx) - (ur * pay - vr * pax)
    s = m * zs + a11 * za
    i_o = prm[IYY] + m * zs * zs + a11 * za * za + a55
    m11 = m + a11
    det = m11 * i_o - s * s
    acc[0] = (i_o * rfx - s * rmy) / det
    acc[4] = (m11 * rmy - s * rfx) / det
    acc[1] = (i_o * rfy + s * rmx) / det
    acc[3] = (m11 * rmx + s * rfy) / det
    acc[2] = rfz / (m + a33)
    acc[5] = rmz / p3[IZZ]


@jit
def implied_delta3(prm: Array, ctx: Array, acc: Array) -> float:
    """Acceleration modulus dV/dt D / V^2 of the canopy point relative to the air."""
    zc = prm[ZC]
    vx, vy, vz = ctx[C_UR] + ctx[C_Q] * zc, ctx[C_VR] - ctx[C_P] * zc, ctx[C_WR]
    dx = acc[0] - ctx[C_CDX] + acc[4] * zc
    dy = acc[1] - ctx[C_CDY] - acc[3] * zc
    dz = acc[2] - ctx[C_CDZ]
    v2 = max(vx * vx + vy * vy + vz * vz, 1e-12)
    vdot = (vx * dx + vy * dy + vz * dz) / math.sqrt(v2)
    return float(vdot * prm[DIAM] / v2)


@jit
def _residual3(d: KernelData, p3: Array, ctx: Array, acc: Array, delta: float) -> float:
    k11, k33 = coefficients(d, delta, ctx[C_ALPHA])
    solve3(d.prm, p3, ctx, k11, k33, acc)
    return implied_delta3(d.prm, ctx, acc) - delta


@jit
def _brent3(d: KernelData, p3: Array, ctx: Array, acc: Array, xa: float, xb: float, xtol: float,
            maxiter: int) -> tuple[float, bool]:
    """Brent's method on the delta residual (the transcription of SciPy's brentq in
    :func:`.fastpath._brent_root`, with the 3-D residual)."""
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _residual3(d, p3, ctx, acc, xpre)
    fcur = _residual3(d, p3, ctx, acc, xcur)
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
        tol = (xtol + _RTOL_BRENT * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < tol:
            return xcur, True
        if abs(spre) > tol and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - tol):
                spre, scur = scur, stry
            else:
                spre, scur = sbis, sbis
        else:
            spre, scur = sbis, sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > tol:
            xcur += scur
        else:
            xcur += tol if sbis > 0.0 else -tol
        fcur = _residual3(d, p3, ctx, acc, xcur)
    return xcur, False


@jit
def accel3(k: Kernel3D, t: float, y: Array, lag: bool, va_lag: Array, guess: float,
           rho_given: float, out: Array, wk: Array) -> int:
    """Accelerations of one state at time t (s) into ``out`` (layout N_OUT3); a status code.

    ``lag``: the canopy force uses ``va_lag`` (air velocity of the canopy point at t - tau, in
    current body axes); otherwise the current one. The density is taken at the canopy point
    unless ``rho_given`` (kg/m^3) is finite. ``wk``: scratch (N_WK), left holding the rotation,
    wind and forces of this state.
    """
    d = k.d
    prm = d.prm
    p3 = k.p3
    ctx = wk
    rotation(y, wk)
    rho = rho_given
    if not math.isfinite(rho):
        rho = density(d.atm_h, d.atm_lr, y[2] - prm[ZC] * wk[R0 + 8])
        if not math.isfinite(rho):
            return ALTITUDE_RANGE
    air_velocity(k, t, y, wk)
    ctx[C_RHO] = rho
    for i in range(6):
        ctx[C_U + i] = y[7 + i]
    alpha = total_alpha(wk[C_VC], wk[C_VC + 1], wk[C_VC + 2])
    ctx[C_ALPHA] = alpha
    for i in range(3):
        wk[C_VA + i] = va_lag[i] if lag else wk[C_VC + i]
    forces3(prm, k.p3, d.cn_x, d.cn_c, d.ct_x, d.ct_c, ctx)
    iterations = 1
    if prm[VARIABLE] == 0.0:
        delta = 0.0
    else:
        tol = prm[TOL]
        d0 = guess
        g0 = _residual3(d, p3, ctx, out, d0)
        d1 = d0 + g0
        converged = abs(g0) <= tol * (1.0 + abs(d1))
        while not converged and iterations < int(prm[MAXIT]):
            iterations += 1
            g1 = _residual3(d, p3, ctx, out, d1)
            denom = g1 - g0
            step = -g1 * (d1 - d0) / denom if abs(denom) > 1e-300 else g1
            d0, g0 = d1, g1
            d1 = d1 + step
            converged = abs(g1) <= tol * (1.0 + abs(d1))
        delta = d1
        if not converged or not math.isfinite(delta):
            r0 = _residual3(d, p3, ctx, out, 0.0)
            if not math.isfinite(r0):
                return NO_CONVERGENCE
            bound = 1.0 + abs(r0) * 4.0 + 10.0
            delta, ok = _brent3(d, p3, ctx, out, -bound, bound, tol, 200)
            if not ok:
                return NO_CONVERGENCE
            if abs(_residual3(d, p3, ctx, out, delta)) > 1e3 * tol * (1 + abs(delta)):
                return NO_FIXED_POINT
    k11, k33 = coefficients(d, delta, alpha)
    solve3(prm, k.p3, ctx, k11, k33, out)
    out[6] = alpha
    out[7] = implied_delta3(prm, ctx, out) if prm[VARIABLE] == 0.0 else delta
    out[8], out[9], out[10] = k11, k33, float(iterations)
    vx, vy, vz = wk[C_VC], wk[C_VC + 1], wk[C_VC + 2]
    out[11] = math.sqrt(vx * vx + vy * vy + vz * vz)
    out[12], out[13], out[14] = wk[W0], wk[W0 + 1], wk[W0 + 2]
    return OK


@jit
def lagged_air_velocity(k: Kernel3D, t_lag: float, y_lag: Array, phi_now: float,
                        out: Array, wk: Array) -> None:
    """Canopy-point air velocity of the state ``y_lag`` at t_lag, in B at t, rotated back by the
    roll accumulated since (phi_now - phi_lag about z): the lag acts in a non-rolling frame.
    ``wk``: scratch (N_WK)."""
    rotation(y_lag, wk)
    air_velocity(k, t_lag, y_lag, wk)
    dphi = phi_now - y_lag[13]
    cs, sn = math.cos(dphi), math.sin(dphi)
    out[0] = wk[C_VC] * cs + wk[C_VC + 1] * sn
    out[1] = -wk[C_VC] * sn + wk[C_VC + 1] * cs
    out[2] = wk[C_VC + 2]


@jit
def state_alpha(k: Kernel3D, t: float, y: Array, wk: Array) -> float:
    """alpha_t (rad) of the canopy point of state ``y`` at time t; ``wk``: scratch (N_WK)."""
    rotation(y, wk)
    air_velocity(k, t, y, wk)
    return total_alpha(wk[C_VC], wk[C_VC + 1], wk[C_VC + 2])


@jit
def derivatives(y: Array, acc: Array, dy: Array, wk: Array) -> None:
    """dy/dt from the state and the accelerations acc[0:6] (kinematics of position, quaternion
    q' = 1/2 q (0, omega), roll angle); ``wk``: scratch (N_WK)."""
    rotation(y, wk)
    u, v, w = y[7], y[8], y[9]
    p, q, r = y[10], y[11], y[12]
    dy[0] = wk[R0 + 0] * u + wk[R0 + 1] * v + wk[R0 + 2] * w
    dy[1] = wk[R0 + 3] * u + wk[R0 + 4] * v + wk[R0 + 5] * w
    dy[2] = -(wk[R0 + 6] * u + wk[R0 + 7] * v + wk[R0 + 8] * w)
    q0, q1, q2, q3 = y[3], y[4], y[5], y[6]
    dy[3] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dy[4] = 0.5 * (q0 * p + q2 * r - q3 * q)
    dy[5] = 0.5 * (q0 * q - q1 * r + q3 * p)
    dy[6] = 0.5 * (q0 * r + q1 * q - q2 * p)
    for i in range(6):
        dy[7 + i] = acc[i]
    dy[13] = r
