"""Trim (equilibrium) of the nonlinear pitch-plane model and its numerical linearization.

Trim
----
Steady motion with q = 0 at frozen altitude: u' = w' = q' = 0 in the equations of
:mod:`parachute_ros.core.model.dynamics`, unknowns (theta, alpha, V) with u = V sin(alpha),
w = V cos(alpha), solved with SciPy's hybrid Powell method.

* alpha = 0 (theta = 0, u = 0, w = V0 = sqrt(2 m g/(rho A CT0))) is always an equilibrium (CN is
  odd): the one the paper's cubic is about.
* Glides (alpha > 0) are bracketed by scanning alpha along the curve where gravity balances the
  canopy force and refined with the full residuals.
* The trim is alpha = 0 when that equilibrium is statically stable in the full model, i.e. the
  constant term of the cubic A0 = m g [N (z_s - z_c) - (a11 - a33) V0] > 0 (N = 1/2 rho V0 A
  dCN/dalpha(0)); otherwise the glide with the smallest alpha.

The Munk moment -(a11 - a33) u w matters here. With a11 = a33 a solid canopy (dCN/dalpha(0) < 0)
glides at its CN = 0 angle alpha_t with theta = 0 and q_bar A CT(alpha_t) = m g. With a33 > a11
(both shipped constant sets, k11 = 1.3, k33 = 2.0 and 0.81, 2.14) the Munk moment pulls towards
alpha = 0, is larger than any moment the shipped hemispherical and flat-circular CN tables can
oppose, and makes alpha = 0 statically stable (A0 > 0): those presets have no glide equilibrium,
and at their CN = 0 angle q' != 0 (see :func:`munk_residual`).

Linearization
-------------
State x = [u, w, q, theta] (altitude and density frozen at the trim), plus, for a time lag tau,
two chains of Pade filter states (order n) that delay the canopy-point velocity (u + q z_c, w) fed
to the canopy force, exactly where :func:`~parachute_ros.core.simulation.simulate.simulate` uses the history
buffer. The Jacobian is taken by central differences D(h) with h_i = 1e-5 * scale_i (scale V0 for
u and w, V0/L for q, 1 rad for theta, V0/max(|C_k|, 1) for filter state k so that the lagged
velocity moves by about h V0), Richardson-extrapolated as 2 D(h/2) - D(h): the odd PCHIP CN table
has a curvature jump at alpha = 0, which gives plain central differences an O(h) error; the
extrapolated value has O(h^2) truncation and O(eps/h) rounding error, about 1e-9 relative on the
eigenvalues. All perturbed states are evaluated in one vectorised call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, linear_sum_assignment, root

from parachute_ros.core.errors import ConfigError, SolverError
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.dynamics import ModelParams, accelerations
from parachute_ros.core.model.system import System

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
FD_RELATIVE_STEP = 1e-5
MAX_PADE_ORDER = 10


@dataclass(frozen=True)
class Trim:
    """Equilibrium of the nonlinear model at a frozen altitude."""

    alpha_rad: float  # angle of attack of the canopy point (= of O, q = 0), rad
    theta_rad: float  # tilt of the axis from the downward vertical, rad
    V0: float  # speed of O (= of the canopy point), m/s
    u: float  # body-x velocity of O, m/s
    w: float  # body-z velocity of O, m/s
    altitude_m: float  # m MSL
    rho: float  # kg/m^3
    residual: float  # max |u'|/g, |w'|/g, |q'| L/g at the solution
    glide_alphas_rad: tuple[float, ...]  # every equilibrium with alpha > 0 found, rad
    alpha_zero_static_margin: float  # A0 / (m g) of the alpha = 0 cubic, kg m/s (> 0: static)


def pade_coefficients(order: int) -> tuple[Array, Array]:
    """(P, Q) of the [n/n] Pade approximant exp(-x) ~ P(x)/Q(x), coefficients of x^0..x^n.

    Q_k = (2n-k)! n! / ((2n)! k! (n-k)!), P_k = (-1)^k Q_k (x = s tau).
    """
    if not 0 <= order <= MAX_PADE_ORDER:
        raise ConfigError(f"pade_order: must be an integer in [0, {MAX_PADE_ORDER}], got {order!r}")
    n = order
    q = np.array([math.factorial(2 * n - k) * math.factorial(n)
                  / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
                  for k in range(n + 1)])
    p = q * (-1.0) ** np.arange(n + 1)
    return p, q


def pade_state_space(order: int, tau_s: float) -> tuple[Array, Array, Array, float]:
    """Controllable realization (A, B, C, D) of the Pade delay P(s tau)/Q(s tau), unit DC gain."""
    p, q = pade_coefficients(order)
    n = order
    qn = q[n]
    alpha = q[:n] / qn  # monic denominator in x = s tau, coefficients x^0..x^(n-1)
    d = p[n] / qn
    r = (p[:n] - d * q[:n]) / qn  # strictly proper remainder
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -alpha
    b = np.zeros(n)
    b[-1] = 1.0
    return a / tau_s, b / tau_s, r.copy(), float(d)


def _glide_scan(system: System, p: ModelParams, rho: float, altitude_m: float) -> list[Array]:
    """Starting points (theta, alpha, V) of the equilibria with alpha > 0.

    Along the curve where gravity balances the canopy force (tan theta = -CN/CT,
    q_bar A |(CN, CT)| = m g) the remaining residual is the pitching acceleration; its sign
    changes bracket the equilibria (exactly so without store drag, a close start with it)."""
    cn_t, ct_t = system.canopy.cn, system.canopy.ct
    al = np.linspace(0.0, float(cn_t.x[-1]), 1801)[1:]
    cn, ct = cn_t(al), ct_t(al)
    th = np.arctan2(-cn, ct)
    v = np.sqrt(2.0 * system.mass_kg * system.gravity_mps2 / (rho * system.area_m2 * np.hypot(cn, ct)))
    qd = accelerations(p, th, v * np.sin(al), v * np.cos(al), 0.0, altitude_m, rho=rho).q_dot
    idx = np.nonzero(qd[:-1] * qd[1:] <= 0.0)[0]
    out = []
    for i in idx:
        f = float(qd[i] / (qd[i] - qd[i + 1])) if qd[i] != qd[i + 1] else 0.0
        out.append(np.array([th[i] + f * (th[i + 1] - th[i]), al[i] + f * (al[i + 1] - al[i]),
                             v[i] + f * (v[i + 1] - v[i])]))
    return out


def cn_zero_angles(system: System) -> list[float]:
    """Angles (rad, > 0) where the canopy CN table crosses zero upwards (static trims of CN)."""
    cn_t = system.canopy.cn
    al = np.linspace(0.0, float(cn_t.x[-1]), 1801)[1:]
    cn = cn_t(al)
    idx = np.nonzero((cn[:-1] < 0.0) & (cn[1:] >= 0.0))[0]
    return [float(al[i] - cn[i] * (al[i + 1] - al[i]) / (cn[i + 1] - cn[i])) for i in idx]


def munk_residual(system: System, alpha_rad: float, *, altitude_m: float = 0.0) -> float:
    """Pitch acceleration q' (rad/s^2) at theta = 0, q = 0, angle of attack ``alpha_rad`` and the
    speed with q_bar A CT = m g: zero exactly when this CN = 0 picture is an equilibrium."""
    p = ModelParams.from_system(system)
    rho = float(atmosphere.density(altitude_m))
    v = math.sqrt(2.0 * system.mass_kg * system.gravity_mps2
                  / (rho * system.area_m2 * float(system.canopy.ct(alpha_rad))))
    acc = accelerations(p, 0.0, v * math.sin(alpha_rad), v * math.cos(alpha_rad), 0.0, altitude_m,
                        rho=rho)
    return float(acc.q_dot)


def find_trim(system: System, *, altitude_m: float = 0.0) -> Trim:
    """Equilibrium at ``altitude_m`` (m MSL); see the module docstring for the choice of trim."""
    p = ModelParams.from_system(system)
    rho = float(atmosphere.density(altitude_m))
    g, m, a_ref = system.gravity_mps2, system.mass_kg, system.area_m2
    v_zero = math.sqrt(2.0 * m * g / (rho * a_ref * float(system.canopy.ct(0.0))))
    scale_q = system.line_length_m / g

    def residual(x: Array) -> Array:
        th, al, v = float(x[0]), float(x[1]), float(x[2]) * v_zero
        acc = accelerations(p, th, v * math.sin(al), v * math.cos(al), 0.0, altitude_m, rho=rho)
        return np.array([float(acc.u_dot) / g, float(acc.w_dot) / g, float(acc.q_dot) * scale_q])

    glides: list[Array] = []
    for start in _glide_scan(system, p, rho, altitude_m):
        sol = root(residual, start / np.array([1.0, 1.0, v_zero]), method="hybr", tol=1e-13)
        x = np.asarray(sol.x, dtype=float)
        new = all(abs(x[1] - y[1]) > 1e-7 for y in glides)
        if sol.success and x[1] > 1e-6 and new and float(np.max(np.abs(residual(x)))) < 1e-8:
            glides.append(x)
    # static stability of alpha = 0: the constant term A0 of the cubic (docs/model.md §5) > 0
    a11, a33, _ = system.apparent_mass.reference_coefficients()
    vol = system.volume_m3
    n0 = 0.5 * rho * v_zero * a_ref * float(system.canopy.cn.derivative(0.0))
    a0 = n0 * (system.z_s - system.z_c) - (a11 - a33) * rho * vol * v_zero
    if glides and a0 <= 0.0:
        sol_x = glides[0]
    else:  # alpha = 0; with store drag the speed is below V0 of the canopy alone
        speed = 1.0
        if abs(float(residual(np.array([0.0, 0.0, 1.0]))[1])) > 1e-12:
            speed = float(brentq(lambda x: float(residual(np.array([0.0, 0.0, x]))[1]), 1e-3, 1.0,
                                 xtol=1e-15, rtol=1e-15))
        sol_x = np.array([0.0, 0.0, speed])
    res = float(np.max(np.abs(residual(sol_x))))
    if not res < 1e-8:
        raise SolverError(f"trim of {system.name!r} at {altitude_m:g} m: residual {res:.3g} "
                          "(no equilibrium with q = 0 found)")
    th, al, v = float(sol_x[0]), float(sol_x[1]), float(sol_x[2]) * v_zero
    return Trim(alpha_rad=al, theta_rad=th, V0=v, u=v * math.sin(al), w=v * math.cos(al),
                altitude_m=float(altitude_m), rho=rho, residual=res,
                glide_alphas_rad=tuple(float(x[1]) for x in glides),
                alpha_zero_static_margin=float(a0))


@dataclass(frozen=True)
class Linearization:
    jacobian: Array  # d xdot / d x, state [u, w, q, theta, filter_u (n), filter_w (n)]
    x0: Array  # trim state
    steps: Array  # central-difference steps used per state
    pade_order: int
    tau_s: float

    def eigen(self) -> tuple[CArray, CArray]:
        vals, vecs = np.linalg.eig(self.jacobian)
        return np.asarray(vals, dtype=complex), np.asarray(vecs, dtype=complex)


def linearize(system: System, trim: Trim, *, tau_s: float = 0.0, pade_order: int = 0,
              relative_step: float = FD_RELATIVE_STEP) -> Linearization:
    """Central-difference Jacobian of the (Pade-lagged) model at ``trim``."""
    p = ModelParams.from_system(system)
    n = pade_order if tau_s > 0.0 else 0
    if n == 0 and tau_s > 0.0:
        raise ConfigError(f"pade_order: a time lag tau = {tau_s:g} s needs a Pade order >= 1, got 0")
    v0, l_ref = trim.V0, system.line_length_m
    xf_eq: Array = np.zeros(0)
    filt: Array = np.zeros(0)
    if n:
        a_f, b_f, c_f, _ = pade_state_space(n, tau_s)
        xf_eq = -np.asarray(np.linalg.solve(a_f, b_f), dtype=float)  # filter state for a unit constant input
        filt = np.asarray(v0 / np.maximum(np.abs(c_f), 1.0), dtype=float)  # lagged-velocity change ~ h V0 per step
    x0 = np.concatenate([[trim.u, trim.w, 0.0, trim.theta_rad], xf_eq * trim.u, xf_eq * trim.w])
    steps = relative_step * np.concatenate([[v0, v0, v0 / l_ref, 1.0], filt, filt])
    jac = 2.0 * _central(p, trim, x0, 0.5 * steps, n, tau_s) - _central(p, trim, x0, steps, n, tau_s)
    if not np.all(np.isfinite(jac)):
        raise SolverError(f"linearization of {system.name!r} produced non-finite derivatives")
    return Linearization(jacobian=jac, x0=x0, steps=steps, pade_order=n, tau_s=float(tau_s))


def _central(p: ModelParams, trim: Trim, x0: Array, steps: Array, n: int, tau_s: float) -> Array:
    """Central differences of the state derivative, all perturbed states in one call."""
    dim = x0.size
    xs = x0[:, None] + np.concatenate([np.diag(steps), -np.diag(steps)], axis=1)
    u, w, q, th = xs[0], xs[1], xs[2], xs[3]
    uc = u + q * p.z_c
    lag: tuple[Array, Array] | None = None
    if n:
        a_f, b_f, c_f, d_f = pade_state_space(n, tau_s)
        fu, fw = xs[4:4 + n], xs[4 + n:]
        lag = (c_f @ fu + d_f * uc, c_f @ fw + d_f * w)
    acc = accelerations(p, th, u, w, q, trim.altitude_m, aero_velocity=lag, rho=trim.rho)
    rows = [acc.u_dot, acc.w_dot, acc.q_dot, q]
    if n:
        rows += list(a_f @ fu + np.outer(b_f, uc)) + list(a_f @ fw + np.outer(b_f, w))
    f = np.vstack([np.broadcast_to(r, (2 * dim,)) for r in rows])
    out: Array = (f[:, :dim] - f[:, dim:]) / (2.0 * steps[None, :])
    return out


def heave_index(vals: CArray, vecs: CArray, trim: Trim, line_length_m: float) -> int:
    """Index of the heave (speed) mode: the eigenvalue whose eigenvector is mostly a change of
    speed along the trim velocity (dimensionless components du/V0, dw/V0, dq L/V0, dtheta),
    real ones preferred; a complex one only when no eigenvalue is real (heave coupled into an
    oscillation at a glide trim)."""
    sa, ca = math.sin(trim.alpha_rad), math.cos(trim.alpha_rad)
    weights = np.array([1.0 / trim.V0, 1.0 / trim.V0, line_length_m / trim.V0, 1.0])
    scores = []
    for i in range(vals.size):
        v = vecs[:4, i] * weights
        norm = float(np.linalg.norm(v))
        real = abs(vals[i].imag) <= 1e-9 * (1.0 + abs(vals[i]))
        speed = abs(complex(sa * v[0] + ca * v[1])) / norm if norm > 0.0 else 0.0
        scores.append((real, speed))
    return int(max(range(vals.size), key=lambda i: scores[i]))


def lag_polynomial(k0: Array, k1: Array, n: Array, *, tau_s: float, pade_order: int) -> Array:
    """Coefficients (highest first, one row per element of ``n``) of Q(s tau) K0(s) + n P(s tau)
    K1(s): the characteristic polynomial K0 + n K1 (coefficients highest first) whose n-term is
    delayed by exp(-s tau) ~ P/Q. Order 0 or tau = 0 gives K0 + n K1."""
    order = pade_order if tau_s > 0.0 else 0
    p, q = pade_coefficients(order)
    powers = tau_s ** np.arange(order + 1)
    a = np.polymul((q * powers)[::-1], k0)
    b = np.polymul((p * powers)[::-1], k1)
    size = max(a.size, b.size)
    a = np.concatenate([np.zeros(size - a.size), a])
    b = np.concatenate([np.zeros(size - b.size), b])
    out: Array = a[None, :] + np.asarray(n, dtype=float).reshape(-1)[:, None] * b[None, :]
    return out


def track_roots(roots_at: Callable[[float], CArray], base: CArray, tau_s: float, *,
                steps: int = 24) -> CArray:
    """Follow the roots ``base`` (at tau = 0) to ``tau_s`` by continuation in equal steps, pairing
    by least total distance at each step; the approximant's extra roots come in from -infinity
    and are left out. Returns the followed roots in the order of ``base``."""
    cur = np.asarray(base, dtype=complex).copy()
    for k in range(1, steps + 1):
        cand = np.asarray(roots_at(tau_s * k / steps), dtype=complex)
        cost = np.abs(cur[:, None] - cand[None, :])
        rows, cols = linear_sum_assignment(cost)
        nxt = cur.copy()
        nxt[rows] = cand[cols]
        cur = nxt
    return cur
