"""Derived outputs of the 3-D filter's states (vectorised over samples).

* tilt theta_t (rad): angle of the symmetry axis from the vertical, acos(C_zz);
* tilt azimuth (rad, clockwise from north): compass direction towards which the canopy leans
  (horizontal projection of the canopy direction -z_B, in ENU (east, north) = (-C_xz, C_yz));
* alpha_t (rad): total angle of attack of the canopy point z_c, atan2(|(u_r + q z_c, v_r - p z_c)|, w_r);
* spin rate (rad/s): the rate about the store's upward axis, -r;
* descent rate (m/s, down +): -h' = (C v_r)_z - w_up; its 1-sigma (:func:`descent_rate_std`)
  from the error covariance P, linearised in the attitude error, air velocity and vertical wind;
* horizontal air speed (m/s): |horizontal part of C v_r|, the air-relative speed of O;
* orientation: the store frame's (FLU) quaternion (x, y, z, w) in ENU and the 3x3 covariance
  of the body-frame attitude error (rad^2; the GRP equal the rotation vector to first order).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.state import IH, IQ, IV, IW, IWUP, quat_model_to_enu
from parachute_ros.core.estimation3d.synthetic import _rot

Array = NDArray[np.float64]
OUTPUT_NAMES = ("tilt", "tilt_azimuth", "alpha_t", "spin_rate", "descent_rate", "horizontal_air_speed",
                "altitude", "wind_up")


def outputs(x: Array, z_c: float) -> dict[str, Array]:
    """Output columns of nominal states ``x`` (K, N_X); ``z_c`` (m) the canopy point."""
    q = x[:, IQ:IQ + 4] / np.linalg.norm(x[:, IQ:IQ + 4], axis=1)[:, None]
    c = _rot(q)
    v = x[:, IV:IV + 3]
    ve = np.einsum("nij,nj->ni", c, v)
    p, qq = x[:, IW], x[:, IW + 1]
    vx, vy = v[:, 0] + qq * z_c, v[:, 1] - p * z_c
    ori = quat_model_to_enu(q)
    return {
        "tilt": np.arccos(np.clip(c[:, 2, 2], -1.0, 1.0)),
        "tilt_azimuth": np.mod(np.arctan2(-c[:, 0, 2], c[:, 1, 2]), 2.0 * np.pi),
        "alpha_t": np.arctan2(np.hypot(vx, vy), v[:, 2]),
        "spin_rate": -x[:, IW + 2],
        "descent_rate": ve[:, 2] - x[:, IWUP],
        "horizontal_air_speed": np.hypot(ve[:, 0], ve[:, 1]),
        "altitude": x[:, IH].copy(), "wind_up": x[:, IWUP].copy(),
        "orientation_x": ori[:, 0], "orientation_y": ori[:, 1], "orientation_z": ori[:, 2],
        "orientation_w": ori[:, 3],
    }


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
