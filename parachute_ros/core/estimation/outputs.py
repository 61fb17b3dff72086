"""The per-step output :class:`Estimate` and its computation from (x, P).

Derived outputs are functions of the kinematic states, their standard deviations propagated to
first order with the exact Jacobians below (the state covariance carries the correlations):

* alpha = atan2(u + q z_c, w): angle of attack of the canopy reference point (rad);
* speed = sqrt(u^2 + w^2) of the origin O (m/s);
* descent_rate = -u sin(theta) + w cos(theta) - wind_up (m/s, positive down: the inertial rate
  -d(altitude)/dt the barometer sees; u, w are relative to the air, wind_up (m/s, up) the
  vertical wind state when the layout has one, else 0);
* lateral_velocity = u cos(theta) + w sin(theta) (m/s, horizontal, towards model x_E = ENU east).
"""

from __future__ import annotations

import functools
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
              "dist_u", "dist_w", "dist_q", "log_k11", "log_k33", "wind_up")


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


def _jacobian_rows(th: Array, u: Array, w: Array, q: Array, z_c: float, wind: bool
                   ) -> dict[str, tuple[Array, ...]]:
    """Rows over (altitude, theta, u, w, q[, wind_up]) of the derived outputs' Jacobians."""
    uc = u + q * z_c
    v2c = np.maximum(uc * uc + w * w, 1e-12)
    vs = np.maximum(np.hypot(u, w), 1e-9)
    s, c = np.sin(th), np.cos(th)
    zero, one = np.zeros_like(th), np.ones_like(th)
    sink = (zero, -u * c - w * s, -s, c, zero)
    rows: dict[str, tuple[Array, ...]] = {"alpha": (zero, zero, w / v2c, -uc / v2c, z_c * w / v2c),
            "speed": (zero, zero, u / vs, w / vs, zero),
            "descent_rate": sink, "lateral_velocity": (zero, -u * s + w * c, c, s, zero)}
    if not wind:
        return rows
    out: dict[str, tuple[Array, ...]] = {k: (*r, zero) for k, r in rows.items()}
    out["descent_rate"] = (*sink, -one)
    out["air_descent_rate"] = (*sink, zero)
    return out


def block_of(layout: StateLayout) -> list[int]:
    """State indices the derived outputs depend on: the kinematic five, then wind_up if present."""
    i = layout.optional("wind_up")
    return [0, 1, 2, 3, 4] if i is None else [0, 1, 2, 3, 4, i]


@functools.lru_cache(maxsize=64)
def _indices(layout: StateLayout) -> tuple[NDArray[np.intp], tuple[tuple[str, int], ...]]:
    """(:func:`block_of` as an index array, (name, index) of the :data:`PARAMETERS` present):
    looked up once per layout, not per sample."""
    params = tuple((n, i) for n in PARAMETERS if (i := layout.optional(n)) is not None)
    return np.asarray(block_of(layout), dtype=np.intp), params


def make_estimate(t: float, x: Array, P: Array, layout: StateLayout, z_c: float, *,
                  nis: Mapping[str, float], accepted: bool, source: str) -> Estimate:
    """One state's :class:`Estimate` (the module docstring's formulas; scalar arithmetic: it runs
    per sample in the live node, :func:`state_columns` is the many-states form)."""
    lo = layout
    th, u, w, q = (float(x[i]) for i in (lo.theta, lo.u, lo.w, lo.q))
    sub, present = _indices(lo)
    m = sub.size
    wind = float(x[sub[5]]) if m > 5 else 0.0
    uc = u + q * z_c
    v2c = max(uc * uc + w * w, 1e-12)
    speed = math.hypot(u, w)
    vs = max(speed, 1e-9)
    s, c = math.sin(th), math.cos(th)
    # rows over (altitude, theta, u, w, q[, wind_up]) of alpha, speed, descent_rate, lateral_velocity
    j = np.zeros((4, m))
    j[0, 2], j[0, 3], j[0, 4] = w / v2c, -uc / v2c, z_c * w / v2c
    j[1, 2], j[1, 3] = u / vs, w / vs
    j[2, 1], j[2, 2], j[2, 3] = -u * c - w * s, -s, c
    j[3, 1], j[3, 2], j[3, 3] = -u * s + w * c, c, s
    if m > 5:
        j[2, 5] = -1.0
    pb = P[:5, :5] if m == 5 else P[sub[:, None], sub]
    pk = P[:5, :5]
    var = np.concatenate([np.diagonal(pk), np.einsum("ij,jk,ik->i", j, pb, j)])
    sd = np.sqrt(np.maximum(var, 0.0)).tolist()
    params: dict[str, float] = {}
    for name, i in present:
        params[name] = float(x[i])
        params[f"{name}_std"] = math.sqrt(max(float(P[i, i]), 0.0))
    return Estimate(t=t, altitude=float(x[lo.altitude]), altitude_std=sd[0], theta=th,
                    theta_std=sd[1], alpha=math.atan2(uc, w), alpha_std=sd[5], u=u,
                    u_std=sd[2], w=w, w_std=sd[3], q=q, q_std=sd[4], speed=speed,
                    speed_std=sd[6], descent_rate=-u * s + w * c - wind, descent_rate_std=sd[7],
                    lateral_velocity=u * c + w * s, lateral_velocity_std=sd[8], nis=dict(nis),
                    accepted=accepted, source=source, covariance=tuple(pk.ravel().tolist()),
                    parameters=params)


def is_finite(e: Estimate) -> bool:
    values = [e.t, *(getattr(e, f) for f in FIELDS), *(getattr(e, f"{f}_std") for f in FIELDS)]
    return (all(map(math.isfinite, values)) and all(map(math.isfinite, e.nis.values()))
            and all(map(math.isfinite, e.covariance))
            and all(map(math.isfinite, e.parameters.values())))


def state_columns(x: Array, pk: Array, pd: Array, layout: StateLayout, z_c: float, *,
                  wind_column: int | None = None) -> dict[str, Array]:
    """:func:`make_estimate`'s values, standard deviations and parameters for many states at
    once: x (N, n), pk (N, m, m) (or (N, m * m) row-major) a covariance block whose first five
    states are the kinematic ones, pd (N, n) = diag(P); ``wind_column``: the position of wind_up
    in the block (required when the layout has it); same formulas. With wind_up also
    ``air_descent_rate`` (m/s, down +: the sink relative to the air) and its std."""
    lo = layout
    wind = lo.has("wind_up")
    if wind and wind_column is None:
        raise ValueError("state_columns: the layout has wind_up; give its column of the block")
    th, u, w, q = (x[:, i] for i in (lo.theta, lo.u, lo.w, lo.q))
    m = math.isqrt(pk[0].size) if pk.shape[0] else 5
    pb = pk.reshape(-1, m, m)
    cols_b = [0, 1, 2, 3, 4] + ([wind_column] if wind and wind_column is not None else [])
    pb = pb[:, cols_b][:, :, cols_b]
    uc = u + q * z_c
    s, c = np.sin(th), np.cos(th)
    sink = -u * s + w * c
    w_up = x[:, lo.index("wind_up")] if wind else np.zeros_like(th)
    cols: dict[str, Array] = {
        "altitude": x[:, lo.altitude], "theta": th, "u": u, "w": w, "q": q,
        "alpha": np.arctan2(uc, w), "speed": np.hypot(u, w), "descent_rate": sink - w_up,
        "lateral_velocity": u * c + w * s}
    if wind:
        cols["air_descent_rate"] = sink
    for i, name in enumerate(("altitude", "theta", "u", "w", "q")):
        cols[f"{name}_std"] = np.sqrt(np.maximum(pb[:, i, i], 0.0))
    for name, rows in _jacobian_rows(th, u, w, q, z_c, wind).items():
        j = np.stack(rows, axis=1)
        cols[f"{name}_std"] = np.sqrt(np.maximum(np.einsum("ki,kij,kj->k", j, pb, j), 0.0))
    for name in PARAMETERS:
        k = lo.optional(name)
        if k is not None:
            cols[name] = x[:, k]
            cols[f"{name}_std"] = np.sqrt(np.maximum(pd[:, k], 0.0))
    return cols
