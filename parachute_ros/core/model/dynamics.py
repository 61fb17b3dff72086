"""Pitch-plane equations of motion of the rigid canopy-store system (docs/model.md §2).

Body axes FRD-like: z along the symmetry axis from canopy to store, x perpendicular in the plane,
q the pitch rate about y; theta is the angle of the z axis from the downward vertical. Velocities
u, w are those of the model origin O (m/s), q in rad/s, accelerations in m/s^2 and rad/s^2.

    (m + a11) u' + S q'   = -(m + a33) q w            + F_x
    (m + a33) w'          = +(m + a11) q u + S q^2    + F_z
    S u' + I_O q'         = -S q w - (a11 - a33) u w  + M_O

with S = m z_s + a11 z_a and I_O = Iyy + m z_s^2 + a11 z_a^2 + a55. The paper's Z equation
prints + signs that violate energy conservation; this is the Kirchhoff form (see the tests).

Every function here is vectorised: the state arguments broadcast against each other, so the same
code serves the simulator (scalars) and the unscented filter (one column per sigma point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from parachute_ros.core.errors import ConvergenceError
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import ApparentMassModel
from parachute_ros.core.model.system import System
from parachute_ros.core.model.tables import CoefficientTable

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ModelParams:
    """Altitude-independent parameters of the model (density enters through the state)."""

    m: float  # kg, physical mass (canopy + lines + store)
    Iyy: float  # kg m^2, about the centre of mass
    z_s: float  # m, centre of mass from O
    z_c: float  # m, canopy centre of pressure from O
    z_a: float  # m, apparent-mass reference point from O
    z_store: float  # m, store CG from O
    Vol: float  # m^3, pi D^3 / 12
    If_per_rho: float  # m^5, I_f / rho = pi D^2 Vol / 16
    D: float  # m
    A: float  # m^2
    g: float  # m/s^2
    store_cds: float  # m^2
    k55: float
    cn: CoefficientTable
    ct: CoefficientTable
    am: ApparentMassModel
    gravity: bool = True
    aero: bool = True

    @classmethod
    def from_system(cls, system: System, *, gravity: bool = True, aero: bool = True) -> ModelParams:
        d = system.canopy.diameter_m
        vol = system.volume_m3
        return cls(
            m=system.mass_kg, Iyy=system.iyy_cm, z_s=system.z_s, z_c=system.z_c, z_a=system.z_a,
            z_store=system.z_store, Vol=vol, If_per_rho=math.pi * d**2 * vol / 16.0, D=d,
            A=system.area_m2, g=system.gravity_mps2, store_cds=system.store.drag_area_m2,
            k55=system.apparent_mass.reference_coefficients()[2],
            cn=system.canopy.cn, ct=system.canopy.ct, am=system.apparent_mass,
            gravity=gravity, aero=aero,
        )


class Accelerations(NamedTuple):
    u_dot: Array  # m/s^2, d u / dt in body axes
    w_dot: Array  # m/s^2
    q_dot: Array  # rad/s^2
    alpha: Array  # rad, angle of attack of the canopy point (current, not lagged)
    delta: Array  # acceleration modulus dV/dt D / V^2 of the canopy point
    k11: Array
    k33: Array
    iterations: int  # fixed-point iterations of the apparent-mass loop (1 for constant k)


class Forces(NamedTuple):
    Fx: Array  # N, body x
    Fz: Array  # N, body z
    M: Array  # N m, about O, positive about +y


def external_forces(
    p: ModelParams,
    rho: ArrayLike,
    theta: ArrayLike,
    u: ArrayLike,
    w: ArrayLike,
    q: ArrayLike,
    *,
    aero_velocity: tuple[ArrayLike, ArrayLike] | None = None,
) -> Forces:
    """Gravity on the physical mass, canopy normal/tangential force, optional store drag.

    ``aero_velocity`` = (u_c, w) of the canopy point used for the canopy force; the time-lag model
    passes the values at t - tau. By default the current ones, u_c = u + q z_c.
    """
    th = np.asarray(theta, dtype=float)
    uu, ww, qq = (np.asarray(x, dtype=float) for x in (u, w, q))
    r = np.asarray(rho, dtype=float)
    zero = np.zeros(np.broadcast(th, uu, ww, qq, r).shape)
    fx, fz, mo = zero.copy(), zero.copy(), zero.copy()
    if p.gravity:
        mg = p.m * p.g
        fx = fx - mg * np.sin(th)
        fz = fz + mg * np.cos(th)
        mo = mo - mg * p.z_s * np.sin(th)
    if p.aero:
        uc, wc = (uu + qq * p.z_c, ww) if aero_velocity is None else aero_velocity
        uc = np.asarray(uc, dtype=float)
        wc = np.asarray(wc, dtype=float)
        alpha = np.arctan2(uc, wc)
        qa = 0.5 * r * (uc * uc + wc * wc) * p.A
        n = qa * p.cn(alpha)
        t = qa * p.ct(alpha)
        fx = fx - n
        fz = fz - t
        mo = mo - p.z_c * n
        if p.store_cds > 0.0:
            us = uu + qq * p.z_store
            vs = np.hypot(us, ww)
            k = 0.5 * r * p.store_cds * vs
            fx = fx - k * us
            fz = fz - k * ww
            mo = mo - p.z_store * k * us
    return Forces(fx, fz, mo)


def _solve_linear(
    p: ModelParams, rho: Array, k11: Array, k33: Array, u: Array, w: Array, q: Array, f: Forces
) -> tuple[Array, Array, Array]:
    a11 = k11 * rho * p.Vol
    a33 = k33 * rho * p.Vol
    a55 = p.k55 * rho * p.If_per_rho
    s = p.m * p.z_s + a11 * p.z_a
    i_o = p.Iyy + p.m * p.z_s**2 + a11 * p.z_a**2 + a55
    rx = -(p.m + a33) * q * w + f.Fx
    rz = (p.m + a11) * q * u + s * q * q + f.Fz
    rm = -s * q * w - (a11 - a33) * u * w + f.M
    m11 = p.m + a11
    det = m11 * i_o - s * s
    return (i_o * rx - s * rm) / det, rz / (p.m + a33), (m11 * rm - s * rx) / det


def _delta(p: ModelParams, u: Array, w: Array, q: Array, ud: Array, wd: Array, qd: Array) -> Array:
    uc = u + q * p.z_c
    v2 = np.maximum(uc * uc + w * w, 1e-12)
    vdot = (uc * (ud + qd * p.z_c) + w * wd) / np.sqrt(v2)
    return vdot * p.D / v2


def accelerations(
    p: ModelParams,
    theta: ArrayLike,
    u: ArrayLike,
    w: ArrayLike,
    q: ArrayLike,
    altitude_m: ArrayLike,
    *,
    aero_velocity: tuple[ArrayLike, ArrayLike] | None = None,
    delta_guess: ArrayLike = 0.0,
    rho: ArrayLike | None = None,
) -> Accelerations:
    """Body-axis accelerations; solves the apparent-mass algebraic loop when k varies.

    ``altitude_m`` is the altitude of the origin O (m MSL); the density (for the canopy force,
    the store drag and the apparent masses) is taken at the canopy reference point, unless
    ``rho`` (kg/m^3) is given.

    Raises :class:`ConvergenceError` when the loop does not converge for some element.
    """
    uu, ww, qq, th = (np.asarray(x, dtype=float) for x in (u, w, q, theta))
    # Density at the canopy reference point (a physical point, so the result does not depend on
    # where the origin O is put): altitude of O minus z_c cos(theta).
    r = (atmosphere.density(np.asarray(altitude_m, dtype=float) - p.z_c * np.cos(th))
         if rho is None else np.asarray(rho, dtype=float))
    shape = np.broadcast(uu, ww, qq, th, r).shape
    f = external_forces(p, r, th, uu, ww, qq, aero_velocity=aero_velocity)
    alpha = np.arctan2(uu + qq * p.z_c, ww)
    am = p.am
    if not am.variable:
        k11, k33 = am.coefficients(np.zeros(shape), alpha)
        ud, wd, qd = _solve_linear(p, r, k11, k33, uu, ww, qq, f)
        delta = _delta(p, uu, ww, qq, ud, wd, qd)
        return Accelerations(ud, wd, qd, np.broadcast_to(alpha, shape), delta, k11, k33, 1)

    # Secant iteration on g(delta) = delta_implied(delta) - delta, element-wise, started from
    # the warm-start guess; the first step is a plain fixed-point step. An element stops
    # iterating once it has converged, so each element's result is the one a scalar call would
    # give (the compiled kernel in .fastpath runs exactly this iteration per element).
    d0 = np.broadcast_to(np.asarray(delta_guess, dtype=float), shape).astype(float)
    k11, k33 = am.coefficients(d0, alpha)
    ud, wd, qd = _solve_linear(p, r, k11, k33, uu, ww, qq, f)
    g0 = _delta(p, uu, ww, qq, ud, wd, qd) - d0
    d1 = d0 + g0
    converged = np.abs(g0) <= am.tolerance * (1.0 + np.abs(d1))
    iterations = 1
    while not np.all(converged) and iterations < am.max_iterations:
        iterations += 1
        active = np.logical_not(converged)
        k11, k33 = am.coefficients(d1, alpha)
        ud, wd, qd = _solve_linear(p, r, k11, k33, uu, ww, qq, f)
        g1 = _delta(p, uu, ww, qq, ud, wd, qd) - d1
        denom = g1 - g0
        safe = np.abs(denom) > 1e-300
        step = np.where(safe, -g1 * (d1 - d0) / np.where(safe, denom, 1.0), g1)
        d_new = d1 + step
        d0, g0 = np.where(active, d1, d0), np.where(active, g1, g0)
        d1 = np.where(active, d_new, d1)
        converged = converged | (np.abs(g1) <= am.tolerance * (1.0 + np.abs(d_new)))
    delta = d1
    if not np.all(converged) or not np.all(np.isfinite(delta)):
        delta = _bracket_fallback(p, r, f, uu, ww, qq, alpha, np.nan_to_num(delta),
                                  converged & np.isfinite(delta), shape)
    k11, k33 = am.coefficients(delta, alpha)
    ud, wd, qd = _solve_linear(p, r, k11, k33, uu, ww, qq, f)
    return Accelerations(ud, wd, qd, np.broadcast_to(alpha, shape), delta, k11, k33, iterations)


def _bracket_fallback(
    p: ModelParams, r: Array, f: Forces, u: Array, w: Array, q: Array, alpha: Array,
    delta: Array, converged: Array, shape: tuple[int, ...],
) -> Array:
    """Solve delta = delta_implied(delta) by Brent's method where fixed-point iteration failed."""
    # flat views, so that 0-d (scalar) calls work too
    b = [np.broadcast_to(x, shape).reshape(-1) for x in (r, f.Fx, f.Fz, f.M, u, w, q, alpha)]
    out = np.array(np.broadcast_to(delta, shape), dtype=float).reshape(-1)
    todo = np.logical_not(np.broadcast_to(np.asarray(converged, dtype=bool), shape).reshape(-1))
    for idx in np.flatnonzero(todo):
        ri, fx, fz, mo, ui, wi, qi, ai = (float(x[idx]) for x in b)
        fi = Forces(np.array(fx), np.array(fz), np.array(mo))

        def residual(d: float, ri: float = ri, fi: Forces = fi, ui: float = ui, wi: float = wi,
                     qi: float = qi, ai: float = ai) -> float:
            k11, k33 = p.am.coefficients(d, ai)
            acc = _solve_linear(p, np.array(ri), k11, k33, np.array(ui), np.array(wi), np.array(qi), fi)
            return float(_delta(p, np.array(ui), np.array(wi), np.array(qi), *acc)) - d

        # delta_implied is bounded (k is clamped to the table), so a wide bracket changes sign.
        bound = 1.0 + abs(residual(0.0)) * 4.0 + 10.0
        try:
            out[idx] = brentq(residual, -bound, bound, xtol=p.am.tolerance, maxiter=200)
        except (ValueError, RuntimeError) as err:
            raise ConvergenceError(
                f"apparent-mass loop did not converge at u={ui:.4g} m/s, w={wi:.4g} m/s, "
                f"q={qi:.4g} rad/s, alpha={math.degrees(ai):.2f} deg within "
                f"{p.am.max_iterations} iterations (tolerance {p.am.tolerance:g}), and "
                f"bracketing failed: {err}"
            ) from err
        if abs(residual(float(out[idx]))) > 1e3 * p.am.tolerance * (1 + abs(out[idx])):
            raise ConvergenceError(
                f"apparent-mass loop has no fixed point at u={ui:.4g} m/s, w={wi:.4g} m/s, "
                f"alpha={math.degrees(ai):.2f} deg (the k(delta) table is discontinuous there)"
            )
    return out.reshape(shape)


def kinematics(theta: ArrayLike, u: ArrayLike, w: ArrayLike) -> tuple[Array, Array]:
    """(dx_E/dt, dh/dt) of the origin O: horizontal velocity and rate of climb, m/s."""
    th = np.asarray(theta, dtype=float)
    uu, ww = np.asarray(u, dtype=float), np.asarray(w, dtype=float)
    xdot = uu * np.cos(th) + ww * np.sin(th)
    zdot_down = -uu * np.sin(th) + ww * np.cos(th)
    return xdot, -zdot_down


def kinetic_energy(p: ModelParams, rho: float, u: ArrayLike, w: ArrayLike, q: ArrayLike,
                   *, k11: float, k33: float) -> Array:
    """1/2 v^T M v including the apparent masses (J)."""
    uu, ww, qq = (np.asarray(x, dtype=float) for x in (u, w, q))
    a11, a33 = k11 * rho * p.Vol, k33 * rho * p.Vol
    a55 = p.k55 * rho * p.If_per_rho
    s = p.m * p.z_s + a11 * p.z_a
    i_o = p.Iyy + p.m * p.z_s**2 + a11 * p.z_a**2 + a55
    return np.asarray(0.5 * ((p.m + a11) * uu**2 + (p.m + a33) * ww**2 + i_o * qq**2
                             + 2 * s * uu * qq), dtype=float)
