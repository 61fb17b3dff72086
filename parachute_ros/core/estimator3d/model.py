"""Process and measurement models of the 3-D filter (compiled, one state per call).

Process (state layout in :mod:`.state`): the 3-D model's accelerations
(:func:`..kernel3d.accel3`, apparent-mass loop, standard-atmosphere density at the canopy point)
evaluated in the frame of the air: the kernel is given zero wind and the air-relative velocity as
its velocity. For a steady wind this is exact (the equations are Galilean invariant; a constant
wind only moves the frame); the wind's accelerations (turbulence) enter as process noise on
the air velocity. Kinematics: q' = q (x) (0, omega) / 2, h' = -(C v_r)_z + w_up,
w_up' = -w_up / tau_w. Integration: classical RK4 (or Heun) with ceil(dt / max_step) substeps.

Measurements, in the IMU's own axes (R = sensor-from-body rotation, r = IMU point in B from O):

    accelerometer  f = R (a_O + omega' x r + omega x (omega x r) - C^T g e_z) + b_a,
                   a_O = v_r' + omega x v_r   (inertial acceleration of O)
    gyro           g = R omega + b_g
    barometer      p = p_std(h - (C r)_z + h' dt) + b_p   (dt: baro stamp after the state's time)

so a spinning body's centripetal specific force at the lever arm is predicted, not read as tilt.
A failed model evaluation (status of :mod:`..kernel`) is reported; the accelerations are then
those of free fall (forces left out), and the caller counts it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..jit import jit
from ..kernel import GRAV, OK, density
from ..kernel3d import N_OUT3, Kernel3D, accel3
from .state import IBA, IBG, IBP, IH, IV, IW, IWUP, N_DYN_X, rotation

Array = NDArray[np.float64]
# FilterModel.prm
P_TAU_W, P_MAX_STEP, P_RK4, P_H_MIN, P_H_MAX = range(5)
N_MPRM = 5


class FilterModel(NamedTuple):
    k: Kernel3D  # the 3-D model with zero wind
    r_imu: Array  # (3,) IMU point in B from O, m
    r_sb: Array  # (3, 3) sensor-from-body rotation
    atm_h: Array  # standard-atmosphere altitude grid, m
    atm_lp: Array  # log pressure on that grid, ln(Pa)
    prm: Array  # (N_MPRM,) tau_w (s), max substep (s), 1 = RK4 / 0 = Heun, altitude clamp (m)


@jit
def accelerations(m: FilterModel, x: Array, acc: Array) -> int:
    """Model accelerations of nominal (or dynamic-part) state ``x`` into ``acc`` (N_OUT3 layout:
    v_r', omega', alpha_t, ...); the kernel's status code."""
    y = np.zeros(14)
    y[2] = min(max(x[IH], m.prm[P_H_MIN]), m.prm[P_H_MAX])
    for i in range(4):
        y[3 + i] = x[i]
    for i in range(3):
        y[7 + i] = x[IV + i]
        y[10 + i] = x[IW + i]
    va = np.zeros(3)
    status = accel3(m.k, 0.0, y, False, va, 0.0, math.nan, acc)
    if status != OK or not math.isfinite(acc[0] + acc[1] + acc[2] + acc[3] + acc[4] + acc[5]):
        c = np.empty((3, 3))
        rotation(x[0:4], c)
        g = m.k.d.prm[GRAV]
        p, q, r = x[IW], x[IW + 1], x[IW + 2]
        u, v, w = x[IV], x[IV + 1], x[IV + 2]
        # free fall: v' = g_B - omega x v, omega' = 0
        acc[0] = g * c[2, 0] - (q * w - r * v)
        acc[1] = g * c[2, 1] - (r * u - p * w)
        acc[2] = g * c[2, 2] - (p * v - q * u)
        acc[3], acc[4], acc[5] = 0.0, 0.0, 0.0
        acc[6] = math.atan2(math.hypot(u, v), w)
        return status if status != OK else 99
    return OK


@jit
def climb_rate(x: Array) -> float:
    """h' (m/s, up) of nominal state ``x``."""
    c = np.empty((3, 3))
    rotation(x[0:4], c)
    return -(c[2, 0] * x[IV] + c[2, 1] * x[IV + 1] + c[2, 2] * x[IV + 2]) + x[IWUP]


@jit
def derivative(m: FilterModel, x: Array, dx: Array) -> int:
    """d/dt of the dynamic part x[0:N_DYN_X] into dx[0:N_DYN_X]; the kernel's status code."""
    acc = np.empty(N_OUT3)
    status = accelerations(m, x, acc)
    p, q, r = x[IW], x[IW + 1], x[IW + 2]
    q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
    dx[0] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dx[1] = 0.5 * (q0 * p + q2 * r - q3 * q)
    dx[2] = 0.5 * (q0 * q - q1 * r + q3 * p)
    dx[3] = 0.5 * (q0 * r + q1 * q - q2 * p)
    for i in range(3):
        dx[IW + i] = acc[3 + i]
        dx[IV + i] = acc[i]
    dx[IH] = climb_rate(x)
    dx[IWUP] = -x[IWUP] / m.prm[P_TAU_W]
    return status


@jit
def propagate(m: FilterModel, x: Array, dt: float) -> int:
    """Integrate the dynamic part of nominal ``x`` over ``dt`` (s) in place; 0 or the first
    failing status. The quaternion is renormalised after each substep."""
    n_sub = max(1, int(math.ceil(dt / m.prm[P_MAX_STEP] - 1e-9)))
    h = dt / n_sub
    n = N_DYN_X
    k1, k2, k3, k4, y = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    status = OK
    rk4 = m.prm[P_RK4] != 0.0
    for _ in range(n_sub):
        s = derivative(m, x, k1)
        status = status if status != OK else s
        if rk4:
            for i in range(n):
                y[i] = x[i] + 0.5 * h * k1[i]
            s = derivative(m, y, k2)
            for i in range(n):
                y[i] = x[i] + 0.5 * h * k2[i]
            s = max(s, derivative(m, y, k3))
            for i in range(n):
                y[i] = x[i] + h * k3[i]
            s = max(s, derivative(m, y, k4))
            for i in range(n):
                x[i] += h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
        else:
            for i in range(n):
                y[i] = x[i] + h * k1[i]
            s = derivative(m, y, k2)
            for i in range(n):
                x[i] += 0.5 * h * (k1[i] + k2[i])
        status = status if status != OK else s
        nq = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        for i in range(4):
            x[i] /= nq
    return status


@jit
def imu_dynamic(m: FilterModel, x: Array, z: Array) -> int:
    """Bias-free accelerometer (z[0:3]) and gyro (z[3:6]) readings of nominal ``x``."""
    acc = np.empty(N_OUT3)
    status = accelerations(m, x, acc)
    c = np.empty((3, 3))
    rotation(x[0:4], c)
    p, q, r = x[IW], x[IW + 1], x[IW + 2]
    u, v, w = x[IV], x[IV + 1], x[IV + 2]
    rx, ry, rz = m.r_imu[0], m.r_imu[1], m.r_imu[2]
    pd, qd, rd = acc[3], acc[4], acc[5]
    # omega x r and omega x (omega x r)
    wrx, wry, wrz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx
    g = m.k.d.prm[GRAV]
    f = np.empty(3)
    f[0] = acc[0] + (q * w - r * v) + (qd * rz - rd * ry) + (q * wrz - r * wry) - g * c[2, 0]
    f[1] = acc[1] + (r * u - p * w) + (rd * rx - pd * rz) + (r * wrx - p * wrz) - g * c[2, 1]
    f[2] = acc[2] + (p * v - q * u) + (pd * ry - qd * rx) + (p * wry - q * wrx) - g * c[2, 2]
    for i in range(3):
        z[i] = m.r_sb[i, 0] * f[0] + m.r_sb[i, 1] * f[1] + m.r_sb[i, 2] * f[2]
        z[3 + i] = m.r_sb[i, 0] * p + m.r_sb[i, 1] * q + m.r_sb[i, 2] * r
    return status


@jit
def imu_add_bias(x: Array, z: Array) -> None:
    for i in range(3):
        z[i] += x[IBA + i]
        z[3 + i] += x[IBG + i]


@jit
def baro_pressure(m: FilterModel, x: Array, dt: float) -> float:
    """Barometer reading (Pa) of nominal ``x``, ``dt`` (s) after the state's time."""
    c = np.empty((3, 3))
    rotation(x[0:4], c)
    dz = c[2, 0] * m.r_imu[0] + c[2, 1] * m.r_imu[1] + c[2, 2] * m.r_imu[2]
    h = x[IH] - dz + climb_rate(x) * dt
    h = min(max(h, m.prm[P_H_MIN]), m.prm[P_H_MAX])
    return density(m.atm_h, m.atm_lp, h) + x[IBP]
