"""Process model fx: the pitch-plane equations integrated over one prediction interval.

Every function takes states of shape ``(..., n)``: one state (the reference path, one sigma point
per call) or ``(2n+1, n)`` (the fast path, all sigma points at once). The arithmetic is the same
element-wise code in both cases, so both paths agree to rounding.

Derivatives (docs/model.md §2 and §6): altitude' = -(z_E)' from :func:`dynamics.kinematics`,
theta' = q, (u', w', q') from :func:`dynamics.accelerations` with the density of the standard
atmosphere at the canopy point (clamped into the table, so no sigma point raises). With a drag
scale s = exp(log_drag_scale) the canopy force is evaluated at the aerodynamic velocity
sqrt(s) (u + q z_c, w): the dynamic pressure scales by s, the angle of attack is unchanged.
The parameter states are constant (random walks through the process noise); the Pade lag states
obey lag' = (2 / tau) (v - lag) for v in (u_c, w).

Integration (``model.integrator``): classical RK4 or Heun's second-order method (explicit
trapezoid: k1 = f(y), k2 = f(y + h k1), y + h (k1 + k2) / 2), with ceil(dt / model.max_step_s)
equal substeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import ConstantApparentMass
from parachute_ros.core.model.dynamics import Accelerations, ModelParams, accelerations, kinematics

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ProcessModel:
    params: ModelParams
    layout: StateLayout
    max_step_s: float  # s, largest RK4 substep
    tau_s: float = 0.0  # s, Pade time lag (0: not modelled)
    disturbance_tau_s: float = 1.0  # s, correlation time of the model-error accelerations
    integrator: str = "rk4"  # rk4 | heun

    def density(self, x: Array) -> Array:
        """kg/m^3 at the canopy reference point: altitude of O minus z_c cos(theta)."""
        lo = self.layout
        return atmosphere.density_clamped(
            x[..., lo.altitude] - self.params.z_c * np.cos(x[..., lo.theta]))

    def aero_velocity(self, x: Array) -> tuple[Array, Array] | None:
        """(u_c, w) seen by the canopy force, with lag and drag scale; None = current, unscaled."""
        lo = self.layout
        i_lag = lo.optional("lag_uc")
        i_s = lo.optional("log_drag_scale")
        if i_lag is None and i_s is None:
            return None
        uc = x[..., lo.u] + x[..., lo.q] * self.params.z_c
        wc = x[..., lo.w]
        if i_lag is not None:
            uc = 2.0 * x[..., i_lag] - uc
            wc = 2.0 * x[..., i_lag + 1] - wc
        if i_s is not None:
            root = np.exp(0.5 * np.clip(x[..., i_s], -10.0, 10.0))
            uc = root * uc
            wc = root * wc
        return uc, wc

    def params_at(self, x: Array, factors: tuple[Array, Array] | None = None) -> ModelParams:
        """Model parameters for state(s) x: with apparent-mass states (or ``factors``, extra
        multipliers on k11 and k33), k11 and k33 become arrays, one value per state."""
        i_k = self.layout.optional("log_k11")
        am = self.params.am
        if (i_k is None and factors is None) or not isinstance(am, ConstantApparentMass):
            return self.params
        k11: Array = np.full(x.shape[:-1], am.k11)
        k33: Array = np.full(x.shape[:-1], am.k33)
        if i_k is not None:
            k11 = k11 * np.exp(np.clip(x[..., i_k], -5.0, 5.0))
            k33 = k33 * np.exp(np.clip(x[..., i_k + 1], -5.0, 5.0))
        if factors is not None:
            k11, k33 = k11 * factors[0], k33 * factors[1]
        # ConstantApparentMass broadcasts its coefficients (np.full), so arrays work per state.
        return replace(self.params, am=replace(am, k11=cast(float, k11), k33=cast(float, k33)))

    def accelerations(self, x: Array, factors: tuple[Array, Array] | None = None
                      ) -> Accelerations:
        lo = self.layout
        return accelerations(
            self.params_at(x, factors), x[..., lo.theta], x[..., lo.u], x[..., lo.w],
            x[..., lo.q], x[..., lo.altitude], rho=self.density(x),
            aero_velocity=self.aero_velocity(x))

    def apparent_mass_sensitivity(self, x: Array, variation: float) -> Array:
        """|change of (u', w', q')| at state(s) x (shape (..., n)) when k11 or k33 changes by the
        fraction ``variation``, combined in quadrature: shape (3, ...) (u', w', q' first)."""
        xs = np.stack([x, x, x])  # (3 variants, ..., n)
        one = 1.0 + variation
        shape = (3,) + (1,) * (xs.ndim - 2)
        f11 = np.broadcast_to(np.array([1.0, one, 1.0]).reshape(shape), xs.shape[:-1])
        f33 = np.broadcast_to(np.array([1.0, 1.0, one]).reshape(shape), xs.shape[:-1])
        acc = self.accelerations(xs, (f11, f33))
        a = np.stack([acc.u_dot, acc.w_dot, acc.q_dot])  # (3 axes, 3 variants, ...)
        return np.hypot(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])

    def body_accelerations(self, x: Array) -> tuple[Array, Array, Array]:
        """(u', w', q'): the model's accelerations plus the disturbance states, if any."""
        acc = self.accelerations(x)
        i_d = self.layout.optional("dist_u")
        if i_d is None:
            return acc.u_dot, acc.w_dot, acc.q_dot
        return acc.u_dot + x[..., i_d], acc.w_dot + x[..., i_d + 1], acc.q_dot + x[..., i_d + 2]

    def derivative(self, x: Array) -> Array:
        lo = self.layout
        ud, wd, qd = self.body_accelerations(x)
        _, hdot = kinematics(x[..., lo.theta], x[..., lo.u], x[..., lo.w])
        d = np.zeros_like(x)
        d[..., lo.altitude] = hdot
        d[..., lo.theta] = x[..., lo.q]
        d[..., lo.u] = ud
        d[..., lo.w] = wd
        d[..., lo.q] = qd
        i_d = lo.optional("dist_u")
        if i_d is not None:
            d[..., i_d:i_d + 3] = -x[..., i_d:i_d + 3] / self.disturbance_tau_s
        i_lag = lo.optional("lag_uc")
        if i_lag is not None and self.tau_s > 0.0:
            k = 2.0 / self.tau_s
            uc = x[..., lo.u] + x[..., lo.q] * self.params.z_c
            d[..., i_lag] = k * (uc - x[..., i_lag])
            d[..., i_lag + 1] = k * (x[..., lo.w] - x[..., i_lag + 1])
        return d

    def substeps(self, dt: float) -> int:
        return max(1, math.ceil(dt / self.max_step_s - 1e-9))

    def propagate(self, x: Array, dt: float) -> Array:
        """State(s) after ``dt`` seconds (RK4 or Heun)."""
        n = self.substeps(dt)
        h = dt / n
        y = np.array(x, dtype=float, copy=True)
        for _ in range(n):
            k1 = self.derivative(y)
            if self.integrator == "heun":
                k2 = self.derivative(y + h * k1)
                y = y + (0.5 * h) * (k1 + k2)
                continue
            k2 = self.derivative(y + 0.5 * h * k1)
            k3 = self.derivative(y + 0.5 * h * k2)
            k4 = self.derivative(y + h * k3)
            y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return y


def process_noise(layout: StateLayout, densities: dict[str, float], dt: float) -> Array:
    """Diagonal Q for a prediction of ``dt`` s: (std density)^2 dt per state (see params.py)."""
    q = np.zeros(layout.n)
    for i, name in enumerate(layout.names):
        q[i] = densities.get(name, 0.0) ** 2 * dt
    return np.diag(q)
