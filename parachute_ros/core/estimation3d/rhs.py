"""The 3-D filter model's hot path: accelerations, one integration substep and the IMU readings
of one nominal state, on the model's arrays passed one by one.

The equations are those of :mod:`.model` (which documents them and wraps these functions for a
:class:`.model.FilterModel`). Reading a field of the nested FilterModel inside a compiled
function counts references to every array of each tuple it reads through, which costs more than
the arithmetic of one evaluation; the callers read the fields once per block of sigma points
into the flat :class:`Arrays`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.state import IAW, IH, IV, IW, IWUP, N_DYN_X, rotation
from parachute_ros.core.jit import jit
from parachute_ros.core.model.kernel import GRAV, K11C, K33C, OK, ZC, density
from parachute_ros.core.model.kernel3d import (
    C_ALPHA,
    C_CDX,
    C_P,
    C_RHO,
    C_U,
    C_UR,
    C_VA,
    N_OUT3,
    N_WK,
    R0,
    forces3,
    solve3,
    total_alpha,
)

Array = NDArray[np.float64]


class Arrays(NamedTuple):
    """The arrays one evaluation reads (:func:`.model.arrays` of a FilterModel)."""
    d: Array  # the kernel's parameters (..kernel: VARIABLE, K11C, ...)
    p3: Array  # its 3-D parameters (..kernel3d)
    cn_x: Array  # CN breakpoints (rad) and PCHIP coefficients
    cn_c: Array
    ct_x: Array  # CT breakpoints and coefficients
    ct_c: Array
    atm_h: Array  # standard-atmosphere altitude grid (m) and log density
    atm_lr: Array
    mprm: Array  # the filter model's own parameters (P_* below)


# FilterModel.prm
P_TAU_W, P_MAX_STEP, P_HEUN_MAX_H, P_H_MIN, P_H_MAX, P_FREEZE, P_VARIABLE, P_TAU_A, P_TAU_P = range(9)
N_MPRM = 9
N_CTX = N_WK  # the kernel's scratch
N_WORK = 5 * N_DYN_X + N_OUT3 + N_CTX  # scratch of a substep (model.propagate) / the IMU readings


@jit
def fallback(g: float, x: Array, c: Array, acc: Array) -> None:
    """Free fall (forces left out, g m/s^2): v' = g_B - omega x v, omega' = 0."""
    p, q, r = x[IW], x[IW + 1], x[IW + 2]
    u, v, w = x[IV], x[IV + 1], x[IV + 2]
    acc[0] = g * c[2, 0] - (q * w - r * v)
    acc[1] = g * c[2, 1] - (r * u - p * w)
    acc[2] = g * c[2, 2] - (p * v - q * u)
    acc[3], acc[4], acc[5] = 0.0, 0.0, 0.0
    acc[6] = math.atan2(math.hypot(u, v), w)


@jit
def forces(a: Arrays, x: Array, k11: float, k33: float, acc: Array, c: Array, ctx: Array) -> int:
    """Accelerations of nominal (or dynamic-part) ``x`` with apparent-mass coefficients k11, k33
    into ``acc`` and its rotation B -> E into ``c`` (:func:`.model.accelerations`); 0 or 99
    (non-finite accelerations: free fall then)."""
    d, mprm = a.d, a.mprm
    rotation(x, c)
    h = min(max(x[IH], mprm[P_H_MIN]), mprm[P_H_MAX])
    zc = d[ZC]
    rho = density(a.atm_h, a.atm_lr, h - zc * c[2, 2])
    ctx[C_RHO] = rho
    for i in range(3):
        for j in range(3):
            ctx[R0 + 3 * i + j] = c[i, j]
    for i in range(3):
        ctx[C_U + i] = x[IV + i]
        ctx[C_P + i] = x[IW + i]
        ctx[C_UR + i] = x[IV + i]
        ctx[C_CDX + i] = c[0, i] * x[IAW] + c[1, i] * x[IAW + 1] + c[2, i] * x[IAW + 2]
    ctx[C_VA], ctx[C_VA + 1], ctx[C_VA + 2] = x[IV] + x[IW + 1] * zc, x[IV + 1] - x[IW] * zc, x[IV + 2]
    alpha = total_alpha(ctx[C_VA], ctx[C_VA + 1], ctx[C_VA + 2])
    ctx[C_ALPHA] = alpha
    forces3(d, a.p3, a.cn_x, a.cn_c, a.ct_x, a.ct_c, ctx)
    solve3(d, a.p3, ctx, k11, k33, acc)
    acc[6], acc[8], acc[9] = alpha, k11, k33
    if not math.isfinite(acc[0] + acc[1] + acc[2] + acc[3] + acc[4] + acc[5]):
        fallback(d[GRAV], x, c, acc)
        return 99
    return OK


@jit
def climb_rate(x: Array, c: Array) -> float:
    """h' (m/s, up) of nominal state ``x`` with its rotation ``c``."""
    return float(-(c[2, 0] * x[IV] + c[2, 1] * x[IV + 1] + c[2, 2] * x[IV + 2]) + x[IWUP])


@jit
def kinematics(mprm: Array, x: Array, acc: Array, c: Array, dx: Array) -> None:
    """d/dt of the dynamic part x[0:N_DYN_X] into dx from its accelerations ``acc`` and rotation ``c``."""
    p, q, r = x[IW], x[IW + 1], x[IW + 2]
    q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
    dx[0] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dx[1] = 0.5 * (q0 * p + q2 * r - q3 * q)
    dx[2] = 0.5 * (q0 * q - q1 * r + q3 * p)
    dx[3] = 0.5 * (q0 * r + q1 * q - q2 * p)
    for i in range(3):
        dx[IW + i] = acc[3 + i]
        dx[IV + i] = acc[i] - (c[0, i] * x[IAW] + c[1, i] * x[IAW + 1] + c[2, i] * x[IAW + 2])
        dx[IAW + i] = -x[IAW + i] / mprm[P_TAU_A]
    dx[IH] = climb_rate(x, c)
    dx[IWUP] = -x[IAW + 2] - x[IWUP] / mprm[P_TAU_W]  # a_w in E (z down), w_up up


@jit
def _derivative(a: Arrays, x: Array, dx: Array, acc: Array, c: Array, ctx: Array) -> int:
    """d/dt of the dynamic part with the apparent masses held (d[K11C], d[K33C])."""
    s = forces(a, x, a.d[K11C], a.d[K33C], acc, c, ctx)
    kinematics(a.mprm, x, acc, c, dx)
    return s


@jit
def substep(a: Arrays, x: Array, h: float, work: Array, c: Array) -> int:
    """One step of h (s) of the dynamic part of ``x`` in place: classical RK4, or Heun when h is at
    most mprm[P_HEUN_MAX_H] (s); the apparent masses held, the quaternion renormalised; 0 or the
    first failing status."""
    n = N_DYN_X
    k1, k2, k3, k4, y = work[0:n], work[n:2 * n], work[2 * n:3 * n], work[3 * n:4 * n], work[4 * n:5 * n]
    acc, ctx = work[5 * n:5 * n + N_OUT3], work[5 * n + N_OUT3:5 * n + N_OUT3 + N_CTX]
    status = _derivative(a, x, k1, acc, c, ctx)
    if h > a.mprm[P_HEUN_MAX_H]:
        for i in range(n):
            y[i] = x[i] + 0.5 * h * k1[i]
        s = _derivative(a, y, k2, acc, c, ctx)
        for i in range(n):
            y[i] = x[i] + 0.5 * h * k2[i]
        s = max(s, _derivative(a, y, k3, acc, c, ctx))
        for i in range(n):
            y[i] = x[i] + h * k3[i]
        s = max(s, _derivative(a, y, k4, acc, c, ctx))
        for i in range(n):
            x[i] += h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
    else:
        for i in range(n):
            y[i] = x[i] + h * k1[i]
        s = _derivative(a, y, k2, acc, c, ctx)
        for i in range(n):
            x[i] += 0.5 * h * (k1[i] + k2[i])
    renormalise(x)
    return status if status != OK else s


@jit
def renormalise(x: Array) -> None:
    """Normalise the quaternion x[0:4] in place."""
    nq = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
    for i in range(4):
        x[i] /= nq


@jit
def readings(g: float, r_imu: Array, r_sb: Array, x: Array, acc: Array, c: Array, z: Array) -> None:
    """Bias-free accelerometer (z[0:3]) and gyro (z[3:6]) readings of nominal ``x`` from its
    accelerations ``acc`` and rotation ``c`` (:func:`.model.imu_dynamic`)."""
    p, q, r = x[IW], x[IW + 1], x[IW + 2]
    u, v, w = x[IV], x[IV + 1], x[IV + 2]
    rx, ry, rz = r_imu[0], r_imu[1], r_imu[2]
    pd, qd, rd = acc[3], acc[4], acc[5]
    # omega x r and omega x (omega x r)
    wrx, wry, wrz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx
    f0 = acc[0] + (q * w - r * v) + (qd * rz - rd * ry) + (q * wrz - r * wry) - g * c[2, 0]
    f1 = acc[1] + (r * u - p * w) + (rd * rx - pd * rz) + (r * wrx - p * wrz) - g * c[2, 1]
    f2 = acc[2] + (p * v - q * u) + (pd * ry - qd * rx) + (p * wry - q * wrx) - g * c[2, 2]
    for i in range(3):
        z[i] = r_sb[i, 0] * f0 + r_sb[i, 1] * f1 + r_sb[i, 2] * f2
        z[3 + i] = r_sb[i, 0] * p + r_sb[i, 1] * q + r_sb[i, 2] * r
