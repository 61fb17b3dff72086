"""The per-step output :class:`Estimate` and its computation from (x, P).

Derived outputs are functions of the kinematic states, their standard deviations propagated to
first order with the exact Jacobians below (the state covariance carries the correlations):

* alpha = atan2(u + q z_c, w): angle of attack of the canopy reference point (rad);
* speed = sqrt(u^2 + w^2) of the origin O (m/s);
* descent_rate = -u sin(theta) + w cos(theta) (m/s, positive down);
* lateral_velocity = u cos(theta) + w sin(theta) (m/s, horizontal, towards model x_E = ENU east).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.state import StateLayout

Array = NDArray[np.float64]
FIELDS = ("altitude", "theta", "alpha", "u", "w", "q", "speed", "descent_rate",
          "lateral_velocity")
PARAMETERS = ("gyro_bias", "accel_bias_x", "accel_bias_z", "baro_bias", "log_drag_scale",
              "dist_u", "dist_w", "dist_q", "log_k11", "log_k33")


@dataclass(frozen=True, slots=True)
class Estimate:
    t: float  # s, stamp of the sample that produced it
    altitude: float  # m MSL, origin O
    altitude_std: float
    theta: float  # rad
    theta_std: float
    alpha: float  # rad
    alpha_std: float
    u: float  # m/s
    u_std: float
    w: float  # m/s
    w_std: float
    q: float  # rad/s
    q_std: float
    speed: float  # m/s
    speed_std: float
    descent_rate: float  # m/s, positive down
    descent_rate_std: float
    lateral_velocity: float  # m/s, horizontal
    lateral_velocity_std: float
    nis: Mapping[str, float]  # NIS of the measurements processed at this step, by sensor
    accepted: bool  # every measurement of this sample passed the gate
    source: str  # imu | baro | init
    covariance: tuple[float, ...]  # 5x5 row-major over (altitude, theta, u, w, q)
    parameters: Mapping[str, float] = field(default_factory=dict)  # biases, drag scale (+_std)

    def row(self) -> dict[str, float]:
        """Values and standard deviations as a flat mapping (CSV columns)."""
        out: dict[str, float] = {"t": self.t}
        for name in FIELDS:
            out[name] = getattr(self, name)
            out[f"{name}_std"] = getattr(self, f"{name}_std")
        return out


def make_estimate(t: float, x: Array, P: Array, layout: StateLayout, z_c: float, *,
                  nis: Mapping[str, float], accepted: bool, source: str) -> Estimate:
    lo = layout
    th, u, w, q = (float(x[i]) for i in (lo.theta, lo.u, lo.w, lo.q))
    uc = u + q * z_c
    v2c = max(uc * uc + w * w, 1e-12)
    speed = math.hypot(u, w)
    vs = max(speed, 1e-9)
    s, c = math.sin(th), math.cos(th)
    # Jacobians over (altitude, theta, u, w, q) of alpha, speed, descent_rate, lateral_velocity
    jac = np.array([[0.0, 0.0, w / v2c, -uc / v2c, z_c * w / v2c],
                    [0.0, 0.0, u / vs, w / vs, 0.0],
                    [0.0, -u * c - w * s, -s, c, 0.0],
                    [0.0, -u * s + w * c, c, s, 0.0]])
    pk = P[:5, :5]
    var = np.concatenate([np.diagonal(pk), np.einsum("ij,jk,ik->i", jac, pk, jac)])
    sd = np.sqrt(np.maximum(var, 0.0)).tolist()
    params: dict[str, float] = {}
    for name in PARAMETERS:
        i = lo.optional(name)
        if i is not None:
            params[name] = float(x[i])
            params[f"{name}_std"] = math.sqrt(max(float(P[i, i]), 0.0))
    return Estimate(t=t, altitude=float(x[lo.altitude]), altitude_std=sd[0], theta=th,
                    theta_std=sd[1], alpha=math.atan2(uc, w), alpha_std=sd[5], u=u, u_std=sd[2],
                    w=w, w_std=sd[3], q=q, q_std=sd[4], speed=speed, speed_std=sd[6],
                    descent_rate=-u * s + w * c, descent_rate_std=sd[7],
                    lateral_velocity=u * c + w * s, lateral_velocity_std=sd[8], nis=dict(nis),
                    accepted=accepted, source=source, covariance=tuple(pk.ravel().tolist()),
                    parameters=params)


def is_finite(e: Estimate) -> bool:
    values = [e.t, *(getattr(e, f) for f in FIELDS), *(getattr(e, f"{f}_std") for f in FIELDS)]
    return (all(map(math.isfinite, values)) and all(map(math.isfinite, e.nis.values()))
            and all(map(math.isfinite, e.covariance))
            and all(map(math.isfinite, e.parameters.values())))


def state_columns(x: Array, pk: Array, pd: Array, layout: StateLayout, z_c: float
                  ) -> dict[str, Array]:
    """:func:`make_estimate`'s values, standard deviations and parameters for many states at
    once: x (N, n), pk (N, 5, 5) = P[:5, :5] (or (N, 25) row-major), pd (N, n) = diag(P); same
    formulas."""
    lo = layout
    th, u, w, q = (x[:, i] for i in (lo.theta, lo.u, lo.w, lo.q))
    uc = u + q * z_c
    v2c = np.maximum(uc * uc + w * w, 1e-12)
    speed = np.hypot(u, w)
    vs = np.maximum(speed, 1e-9)
    s, c = np.sin(th), np.cos(th)
    zero = np.zeros_like(th)
    jac = {
        "alpha": (zero, zero, w / v2c, -uc / v2c, z_c * w / v2c),
        "speed": (zero, zero, u / vs, w / vs, zero),
        "descent_rate": (zero, -u * c - w * s, -s, c, zero),
        "lateral_velocity": (zero, -u * s + w * c, c, s, zero),
    }
    p5 = pk.reshape(-1, 5, 5)
    cols: dict[str, Array] = {
        "altitude": x[:, lo.altitude], "theta": th, "u": u, "w": w, "q": q,
        "alpha": np.arctan2(uc, w), "speed": speed, "descent_rate": -u * s + w * c,
        "lateral_velocity": u * c + w * s}
    for i, name in enumerate(("altitude", "theta", "u", "w", "q")):
        cols[f"{name}_std"] = np.sqrt(np.maximum(p5[:, i, i], 0.0))
    for name, rows in jac.items():
        j = np.stack(rows, axis=1)
        cols[f"{name}_std"] = np.sqrt(np.maximum(np.einsum("ki,kij,kj->k", j, p5, j), 0.0))
    for name in PARAMETERS:
        k = lo.optional(name)
        if k is not None:
            cols[name] = x[:, k]
            cols[f"{name}_std"] = np.sqrt(np.maximum(pd[:, k], 0.0))
    return cols
