"""Process and measurement models of the 3-D filter (compiled, one state per call).

Process (state layout in :mod:`.state`): the 3-D model's accelerations
(:func:`..kernel3d.accel3`, apparent-mass loop, standard-atmosphere density at the canopy point)
evaluated in the frame moving with the air at that instant: the kernel's velocity is the
air-relative velocity (body-axis wind c = 0) and its wind rate c' = C^T a_w the air's
acceleration a_w (gust state). The kernel's v' is then the inertial (ground) velocity rate and
the air-relative one is v_r' = v' - C^T a_w. A steady wind leaves the equations unchanged (they
are Galilean invariant; it only moves the frame); a gust acts on the apparent mass (the
kernel's A_T c' term), which the accelerometer sees. Kinematics: q' = q (x) (0, omega) / 2,
h' = -(C v_r)_z + w_up, w_up' = -a_w,z(up) - w_up / tau_w, a_w' = -a_w / tau_a. Integration:
ceil(dt / max_step) substeps, each classical RK4, or Heun when it is at most the model's
``P_HEUN_MAX_H`` (``integrator`` of :class:`.config.Config3D`). The sensor biases are constant over
an interval, except a Gauss-Markov barometer offset (``baro_bias_tau_s`` of
:class:`.config.Config3D`): b_p' = -b_p / tau, exactly b_p exp(-dt / tau)
(:func:`decay_baro_offset`, applied to every sigma point after the dynamic part).

Measurements, in the IMU's own axes (R = sensor-from-body rotation, r = IMU point in B from O):

    accelerometer  f = R (a_O + omega' x r + omega x (omega x r) - C^T g e_z) + b_a,
                   a_O = v' + omega x v_r   (inertial acceleration of O, v' the kernel's)
    gyro           g = R omega + b_g
    barometer      p = p_std(h - (C r)_z + h' dt) + b_p   (dt: baro stamp after the state's time)

so a spinning body's centripetal specific force at the lever arm is predicted, not read as tilt.
With ``freeze`` (the default, :class:`.config.Config3D`) the apparent-mass coefficients k11, k33
are evaluated once per IMU interval at the posterior mean (the apparent-mass loop) and held over
that interval's sigma points and substeps: they vary on the time scale of the descent, not of one
2.5-10 ms interval, and the loop is most of the model's cost. A failed model evaluation (status
of :mod:`..kernel`) is reported; the accelerations are then
those of free fall (forces left out), and the caller counts it. The held-coefficient evaluation
itself is :mod:`.rhs` (the hot path on the model's arrays); :func:`propagate_rows` and
:func:`imu_rows` evaluate a block of sigma points with one read of the model's fields.
"""


from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.rhs import (
    N_CTX,
    P_FREEZE,
    P_H_MAX,
    P_H_MIN,
    P_HEUN_MAX_H,
    P_MAX_STEP,
    P_TAU_P,
    P_VARIABLE,
    Arrays,
    climb_rate,
    fallback,
    forces,
    kinematics,
    readings,
    renormalise,
    substep,
)
from parachute_ros.core.estimation3d.rhs import N_WORK as N_WORK  # re-export: the scratch size callers allocate
from parachute_ros.core.estimation3d.state import IBA, IBG, IBP, IH, IV, IW, N_DYN_X, rotation
from parachute_ros.core.jit import jit
from parachute_ros.core.model.kernel import GRAV, K11C, K33C, OK, VARIABLE, density
from parachute_ros.core.model.kernel3d import N_OUT3, Kernel3D, accel3

Array = NDArray[np.float64]


class FilterModel(NamedTuple):
    k: Kernel3D  # the 3-D model with zero wind
    r_imu: Array  # (3,) IMU point in B from O, m
    r_sb: Array  # (3, 3) sensor-from-body rotation
    atm_h: Array  # standard-atmosphere altitude grid, m
    atm_lp: Array  # log pressure on that grid, ln(Pa)
    prm: Array  # (N_MPRM,) tau_w (s), max substep (s), longest Heun substep (s; longer ones RK4), altitude clamp,
    # 1 = freeze the apparent mass over an interval, the model's own VARIABLE flag, tau_a (s),
    # tau of the barometer offset (s; 0: a random walk, no decay)


@jit
def freeze_apparent_mass(m: FilterModel, x: Array) -> int:
    """With ``P_FREEZE``: evaluate k11, k33 (the apparent-mass loop) at nominal ``x`` and hold
    them (the kernel's constant-coefficient mode) until the next call; the kernel's status."""
    if m.prm[P_FREEZE] == 0.0:
        return OK
    d = m.k.d.prm
    d[VARIABLE] = m.prm[P_VARIABLE]
    acc = np.empty(N_OUT3)
    status = accelerations(m, x, acc, np.empty((3, 3)), np.empty(N_CTX))
    if status == OK:
        d[K11C], d[K33C] = acc[8], acc[9]
    d[VARIABLE] = 0.0
    return status


@jit
def accelerations(m: FilterModel, x: Array, acc: Array, c: Array, ctx: Array) -> int:
    """Model accelerations of nominal (or dynamic-part) state ``x`` into ``acc`` (N_OUT3 layout:
    v' (inertial, in B), omega', alpha_t; k11, k33 at 8, 9; the gust a_w included) and its
    rotation B -> E into ``c``; ``ctx`` (N_CTX) scratch.
    Returns the kernel's status (99: non-finite accelerations)."""
    d = m.k.d.prm
    k11, k33 = d[K11C], d[K33C]
    if d[VARIABLE] != 0.0:  # the apparent-mass loop (without the gust) for k11, k33
        rotation(x[0:4], c)
        y = np.zeros(14)
        y[2] = min(max(x[IH], m.prm[P_H_MIN]), m.prm[P_H_MAX])
        for i in range(4):
            y[3 + i] = x[i]
        for i in range(3):
            y[7 + i] = x[IV + i]
            y[10 + i] = x[IW + i]
        status = accel3(m.k, 0.0, y, False, np.zeros(3), 0.0, math.nan, acc, ctx)
        if status != OK:
            fallback(d[GRAV], x, c, acc)
            return status
        k11, k33 = acc[8], acc[9]
    return forces(arrays(m), x, k11, k33, acc, c, ctx)


@jit
def arrays(m: FilterModel) -> Arrays:
    """The flat :class:`.rhs.Arrays` of ``m``."""
    kd = m.k.d
    return Arrays(kd.prm, m.k.p3, kd.cn_x, kd.cn_c, kd.ct_x, kd.ct_c, kd.atm_h, kd.atm_lr, m.prm)


@jit
def derivative(m: FilterModel, x: Array, dx: Array, acc: Array, c: Array, ctx: Array) -> int:
    """d/dt of the dynamic part x[0:N_DYN_X] into dx[0:N_DYN_X]; the kernel's status code."""
    status = accelerations(m, x, acc, c, ctx)
    kinematics(m.prm, x, acc, c, dx)
    return status


@jit
def propagate(m: FilterModel, x: Array, dt: float, work: Array, c: Array) -> int:
    """Integrate the dynamic part of nominal ``x`` over ``dt`` (s) in place: ceil(dt / max_step)
    substeps of RK4 or Heun (:func:`.rhs.substep`), the quaternion renormalised after each; 0 or the
    first failing status. ``work`` (N_WORK) and ``c`` (3, 3) are scratch."""
    n_sub = max(1, math.ceil(dt / m.prm[P_MAX_STEP] - 1e-9))
    h = dt / n_sub
    if m.k.d.prm[VARIABLE] != 0.0:
        return _propagate_variable(m, x, h, n_sub, work, c)
    a = arrays(m)
    status = OK
    for _ in range(n_sub):
        s = substep(a, x, h, work, c)
        status = status if status != OK else s
    return status


@jit
def propagate_rows(m: FilterModel, X: Array, lo: int, hi: int, dt: float, work: Array, c: Array) -> int:
    """:func:`propagate` of the rows lo..hi-1 of ``X`` (same results); the first failing status."""
    a = arrays(m)
    d, mprm = a.d, a.mprm
    n_sub = max(1, math.ceil(dt / mprm[P_MAX_STEP] - 1e-9))
    h = dt / n_sub
    status = OK
    for i in range(lo, hi):
        x = X[i]
        if d[VARIABLE] != 0.0:
            s = _propagate_variable(m, x, h, n_sub, work, c)
            status = status if status != OK else s
            continue
        for _ in range(n_sub):
            s = substep(a, x, h, work, c)
            status = status if status != OK else s
    return status


@jit
def _propagate_variable(m: FilterModel, x: Array, h: float, n_sub: int, work: Array, c: Array) -> int:
    """:func:`propagate` with the apparent-mass loop at every evaluation (not held)."""
    n = N_DYN_X
    k1, k2, k3, k4, y = work[0:n], work[n:2 * n], work[2 * n:3 * n], work[3 * n:4 * n], work[4 * n:5 * n]
    acc, ctx = work[5 * n:5 * n + N_OUT3], work[5 * n + N_OUT3:5 * n + N_OUT3 + N_CTX]
    status = OK
    rk4 = h > m.prm[P_HEUN_MAX_H]
    for _ in range(n_sub):
        s = derivative(m, x, k1, acc, c, ctx)
        status = status if status != OK else s
        if rk4:
            for i in range(n):
                y[i] = x[i] + 0.5 * h * k1[i]
            s = derivative(m, y, k2, acc, c, ctx)
            for i in range(n):
                y[i] = x[i] + 0.5 * h * k2[i]
            s = max(s, derivative(m, y, k3, acc, c, ctx))
            for i in range(n):
                y[i] = x[i] + h * k3[i]
            s = max(s, derivative(m, y, k4, acc, c, ctx))
            for i in range(n):
                x[i] += h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
        else:
            for i in range(n):
                y[i] = x[i] + h * k1[i]
            s = derivative(m, y, k2, acc, c, ctx)
            for i in range(n):
                x[i] += 0.5 * h * (k1[i] + k2[i])
        status = status if status != OK else s
        renormalise(x)
    return status


@jit
def imu_dynamic(m: FilterModel, x: Array, z: Array, work: Array, c: Array) -> int:
    """Bias-free accelerometer (z[0:3]) and gyro (z[3:6]) readings of nominal ``x``."""
    acc, ctx = work[0:N_OUT3], work[N_OUT3:N_OUT3 + N_CTX]
    status = accelerations(m, x, acc, c, ctx)
    readings(m.k.d.prm[GRAV], m.r_imu, m.r_sb, x, acc, c, z)
    return status


@jit
def imu_rows(m: FilterModel, X: Array, Z: Array, lo: int, hi: int, work: Array, c: Array) -> int:
    """:func:`imu_dynamic` of the rows lo..hi-1 of ``X`` into those of ``Z``; the first failing status."""
    a = arrays(m)
    d = a.d
    r_imu, r_sb = m.r_imu, m.r_sb
    acc, ctx = work[0:N_OUT3], work[N_OUT3:N_OUT3 + N_CTX]
    status = OK
    for i in range(lo, hi):
        if d[VARIABLE] != 0.0:
            s = accelerations(m, X[i], acc, c, ctx)
        else:
            s = forces(a, X[i], d[K11C], d[K33C], acc, c, ctx)
        readings(d[GRAV], r_imu, r_sb, X[i], acc, c, Z[i])
        status = status if status != OK else s
    return status


@jit
def imu_add_bias(x: Array, z: Array) -> None:
    for i in range(3):
        z[i] += x[IBA + i]
        z[3 + i] += x[IBG + i]


@jit
def decay_baro_offset(m: FilterModel, x: Array, dt: float) -> None:
    """The barometer offset's Gauss-Markov decay over dt (s): b_p times exp(-dt / tau) when its
    tau (``P_TAU_P``) is set; a random walk (tau 0) is left as it is."""
    tau = m.prm[P_TAU_P]
    if tau > 0.0:
        x[IBP] *= math.exp(-dt / tau)


@jit
def baro_pressure(m: FilterModel, x: Array, dt: float, c: Array) -> float:
    """Barometer reading (Pa) of nominal ``x``, ``dt`` (s) after the state's time."""
    rotation(x[0:4], c)
    dz = c[2, 0] * m.r_imu[0] + c[2, 1] * m.r_imu[1] + c[2, 2] * m.r_imu[2]
    h = x[IH] - dz + climb_rate(x, c) * dt
    h = min(max(h, m.prm[P_H_MIN]), m.prm[P_H_MAX])
    return float(density(m.atm_h, m.atm_lp, h) + x[IBP])
