"""Derived outputs of the 3-D filter's states (one compiled row function, vectorised over samples).

* tilt theta_t (rad): angle of the symmetry axis from the vertical, acos(C_zz);
* tilt azimuth (rad, clockwise from north): compass direction towards which the canopy leans
  (horizontal projection of the canopy direction -z_B, in ENU (east, north) = (-C_xz, C_yz));
* alpha_t (rad): total angle of attack of the canopy point z_c, atan2(|(u_r + q z_c, v_r - p z_c)|, w_r);
* spin rate (rad/s): the rate about the store's upward axis, -r;
* descent rate (m/s, down +): -h' = (C v_r)_z - w_up; its 1-sigma (:func:`descent_rate_std`)
  from the error covariance P, linearised in the attitude error, air velocity and vertical wind;
* horizontal air speed (m/s): |horizontal part of C v_r|, the air-relative speed of O;
* u, v, w (m/s): the air-relative velocity of O in B; p, q, r (rad/s): the body rates; speed
  (m/s): |v_r|; east air velocity (m/s): the east component of C v_r;
* orientation: the store frame's (FLU) quaternion (x, y, z, w) in ENU and the 3x3 covariance
  of the body-frame attitude error (rad^2; the GRP equal the rotation vector to first order).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.state import IH, IQ, IV, IW, IWUP, quat_model_to_enu
from parachute_ros.core.estimation3d.state import rotations as _rot
from parachute_ros.core.jit import jit

Array = NDArray[np.float64]
OUTPUT_NAMES = ("tilt", "tilt_azimuth", "alpha_t", "spin_rate", "descent_rate", "horizontal_air_speed",
                "altitude", "wind_up")
ROW_NAMES = (*OUTPUT_NAMES, "u", "v", "w", "p", "q", "r", "speed", "east_air_velocity")
N_ROW = len(ROW_NAMES)
I_AZIMUTH = 1  # the one angle of ROW_NAMES defined modulo 2 pi


@jit
def output_row(x: Array, z_c: float, out: Array) -> None:
    """The ROW_NAMES outputs of one nominal state ``x`` (N_X,) into ``out`` (N_ROW,)."""
    q0, q1, q2, q3 = x[IQ], x[IQ + 1], x[IQ + 2], x[IQ + 3]
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    c02 = 2.0 * (q1 * q3 + q0 * q2)
    c12 = 2.0 * (q2 * q3 - q0 * q1)
    c22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    u, v, w = x[IV], x[IV + 1], x[IV + 2]
    ve0 = (1.0 - 2.0 * (q2 * q2 + q3 * q3)) * u + 2.0 * (q1 * q2 - q0 * q3) * v + c02 * w
    ve1 = 2.0 * (q1 * q2 + q0 * q3) * u + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * v + c12 * w
    ve2 = 2.0 * (q1 * q3 - q0 * q2) * u + 2.0 * (q2 * q3 + q0 * q1) * v + c22 * w
    p, qq, r = x[IW], x[IW + 1], x[IW + 2]
    out[0] = math.acos(min(1.0, max(-1.0, c22)))
    az = math.atan2(-c02, c12)
    out[1] = az + 2.0 * math.pi if az < 0.0 else az
    out[2] = math.atan2(math.hypot(u + qq * z_c, v - p * z_c), w)
    out[3] = -r
    out[4] = ve2 - x[IWUP]
    out[5] = math.hypot(ve0, ve1)
    out[6] = x[IH]
    out[7] = x[IWUP]
    out[8], out[9], out[10] = u, v, w
    out[11], out[12], out[13] = p, qq, r
    out[14] = math.sqrt(u * u + v * v + w * w)
    out[15] = ve0


@jit
def output_rows(x: Array, z_c: float, out: Array) -> None:
    """:func:`output_row` of every row of ``x`` (K, N_X) into ``out`` (K, N_ROW)."""
    for k in range(x.shape[0]):
        output_row(x[k], z_c, out[k])


def outputs(x: Array, z_c: float) -> dict[str, Array]:
    """Output columns of nominal states ``x`` (K, N_X); ``z_c`` (m) the canopy point."""
    xs = np.ascontiguousarray(x, dtype=float)
    rows = np.empty((xs.shape[0], N_ROW))
    output_rows(xs, float(z_c), rows)
    o = {name: rows[:, i].copy() for i, name in enumerate(OUTPUT_NAMES)}
    q = xs[:, IQ:IQ + 4] / np.linalg.norm(xs[:, IQ:IQ + 4], axis=1)[:, None]
    ori = quat_model_to_enu(q)
    for k, name in enumerate(("x", "y", "z", "w")):
        o[f"orientation_{name}"] = ori[:, k]
    return o


def descent_rate_std(x: Array, P: Array) -> Array:
    """1-sigma (m/s) of the descent rate (C v_r)_z - w_up of states ``x`` (K, N_X) with error
    covariances ``P`` (K, N_E, N_E). The body-frame attitude error (the GRP equal the rotation
    vector to first order) dtheta moves C v_r by C (dtheta x v_r), so the gradient is
    (v_r x C_z, C_z, -1) on (attitude, air velocity, vertical wind), C_z the third row of C."""
    q = x[:, IQ:IQ + 4] / np.linalg.norm(x[:, IQ:IQ + 4], axis=1)[:, None]
    cz = _rot(q)[:, 2, :]
    v = x[:, IV:IV + 3]
    j = np.zeros((x.shape[0], P.shape[1]))
    j[:, 0:3] = np.cross(v, cz)
    j[:, IV - 1:IV + 2] = cz
    j[:, IWUP - 1] = -1.0
    out: Array = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", j, P, j), 0.0))
    return out
