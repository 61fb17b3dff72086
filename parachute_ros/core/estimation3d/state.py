"""State layout of the 3-D quaternion UKF and the quaternion / Rodrigues-parameter algebra.

Nominal state x (N_X = 22, SI units, angles rad)::

    x = [q0, q1, q2, q3,  p, q, r,  u_r, v_r, w_r,  h,  w_up,  a_w(3),  b_g(3),  b_a(3),  b_p]

(q0..q3): unit quaternion (scalar first) of the model body axes B in the model earth frame E
(x east, y south, z down), the convention of :mod:`..kernel3d`; (p, q, r): body rates in B;
(u_r, v_r, w_r): velocity of the origin O relative to the air, in B; h: altitude of O (m MSL);
w_up: vertical wind (m/s, up); a_w: acceleration of the air (gusts) in E (m/s^2, first-order
Gauss-Markov; w_up' = -a_w,z - w_up / tau_w); b_g, b_a: gyro (rad/s) and
accelerometer (m/s^2) biases in the IMU's own axes; b_p: barometer offset (Pa).

Error state e (N_E = 21): the attitude error as the generalized Rodrigues parameters (GRP,
a = 1, f = 2 (a + 1) = 4; Crassidis & Markley 2003) of the body-frame rotation
dq = q_hat^-1 (x) q (right, body-frame error: q = q_hat (x) dq, Hamilton product), then the other
18 components as they are. The first N_DYN_E = 14 error components (attitude, rates, air
velocity, altitude, vertical wind, air acceleration) are the ones the dynamics depend on; the sensor biases come
last, so that a lower Cholesky factor's columns >= N_DYN_E leave the dynamic part of their sigma
points at the mean (the compiled path propagates those once).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.jit import jit

Array = NDArray[np.float64]

N_X, N_E = 22, 21
IQ, IW, IV, IH, IWUP, IAW, IBG, IBA, IBP = 0, 4, 7, 10, 11, 12, 15, 18, 21  # nominal indices
N_DYN_X, N_DYN_E = 15, 14  # dynamic part: x[0:15], e[0:14]
N_OUT_E = 11  # error components the outputs and the NEES depend on: attitude 3, rates 3, air velocity 3, h, w_up
GRP_A, GRP_F = 1.0, 4.0
ERROR_NAMES = ("att_x", "att_y", "att_z", "p", "q", "r", "u_r", "v_r", "w_r", "altitude", "wind_up",
               "air_accel_x", "air_accel_y", "air_accel_z",
               "gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "accel_bias_x", "accel_bias_y",
               "accel_bias_z", "baro_bias")


@jit
def qmul(a: Array, b: Array, out: Array) -> None:
    """Hamilton product a (x) b of scalar-first quaternions into ``out`` (may not alias)."""
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]


@jit
def grp_to_quat(dp: Array, out: Array) -> None:
    """Error quaternion of GRP ``dp`` (3,) (Crassidis & Markley 2003, eq. 33)."""
    n2 = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]
    a, f = GRP_A, GRP_F
    q0 = (-a * n2 + f * math.sqrt(f * f + (1.0 - a * a) * n2)) / (f * f + n2)
    s = (a + q0) / f
    out[0], out[1], out[2], out[3] = q0, s * dp[0], s * dp[1], s * dp[2]


@jit
def quat_to_grp(dq: Array, out: Array) -> None:
    """GRP of an error quaternion (sign chosen with dq0 >= 0, the shorter rotation)."""
    sgn = 1.0 if dq[0] >= 0.0 else -1.0
    s = GRP_F / (GRP_A + sgn * dq[0])
    out[0], out[1], out[2] = s * sgn * dq[1], s * sgn * dq[2], s * sgn * dq[3]


@jit
def normalize(q: Array) -> None:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n


@jit
def to_error(x: Array, q_ref: Array, e: Array) -> None:
    """Error coordinates of nominal ``x`` against the reference attitude ``q_ref``."""
    a0, a1, a2, a3 = q_ref[0], -q_ref[1], -q_ref[2], -q_ref[3]
    b0, b1, b2, b3 = x[0], x[1], x[2], x[3]
    d0 = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    d1 = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    d2 = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    d3 = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    sgn = 1.0 if d0 >= 0.0 else -1.0
    s = sgn * GRP_F / (GRP_A + sgn * d0)
    e[0], e[1], e[2] = s * d1, s * d2, s * d3
    for i in range(3, N_E):
        e[i] = x[i + 1]


@jit
def from_error(e: Array, q_ref: Array, x: Array) -> None:
    """Nominal state of error coordinates ``e`` about the reference attitude ``q_ref``."""
    n2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    a, f = GRP_A, GRP_F
    b0 = (-a * n2 + f * math.sqrt(f * f + (1.0 - a * a) * n2)) / (f * f + n2)
    s = (a + b0) / f
    b1, b2, b3 = s * e[0], s * e[1], s * e[2]
    a0, a1, a2, a3 = q_ref[0], q_ref[1], q_ref[2], q_ref[3]
    x0 = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    x1 = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    x2 = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    x3 = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    nq = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3)
    x[0], x[1], x[2], x[3] = x0 / nq, x1 / nq, x2 / nq, x3 / nq
    for i in range(3, N_E):
        x[i + 1] = e[i]


@jit
def rotation(q: Array, c: Array) -> None:
    """Rotation matrix B -> E of the (unnormalised) scalar-first quaternion ``q``."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    c[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    c[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    c[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    c[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    c[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    c[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    c[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    c[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    c[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)


def rotations(q: Array) -> Array:
    """(N, 3, 3) rotation matrices B -> E of (N, 4) unit scalar-first quaternions (vectorised :func:`rotation`)."""
    q0, q1, q2, q3 = q.T
    c = np.empty((q.shape[0], 3, 3))
    c[:, 0, 0] = 1 - 2 * (q2 * q2 + q3 * q3)
    c[:, 0, 1] = 2 * (q1 * q2 - q0 * q3)
    c[:, 0, 2] = 2 * (q1 * q3 + q0 * q2)
    c[:, 1, 0] = 2 * (q1 * q2 + q0 * q3)
    c[:, 1, 1] = 1 - 2 * (q1 * q1 + q3 * q3)
    c[:, 1, 2] = 2 * (q2 * q3 - q0 * q1)
    c[:, 2, 0] = 2 * (q1 * q3 - q0 * q2)
    c[:, 2, 1] = 2 * (q2 * q3 + q0 * q1)
    c[:, 2, 2] = 1 - 2 * (q1 * q1 + q2 * q2)
    return c


def quat_enu_to_model(q_xyzw: Array) -> Array:
    """(N, 4) scalar-first quaternions of B in E from store-frame (FLU) quaternions (x, y, z, w)
    in ENU (the inverse of :func:`..simulate3d.orientation_enu`)."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.column_stack([q[:, 3], q[:, 0], -q[:, 1], -q[:, 2]])


def quat_model_to_enu(q_wxyz: Array) -> Array:
    """(N, 4) store-frame quaternions (x, y, z, w) in ENU from scalar-first B-in-E quaternions."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.column_stack([q[:, 1], -q[:, 2], -q[:, 3], q[:, 0]])
