"""Linearised 3-D coning modes of the axisymmetric model (docs/model.md §10.9).

About steady descent (alpha_t = 0, w = V0, u = v = p = q = 0) with a steady spin r = Omega about
the body z axis, the transverse motion of both planes combines into complex variables
(Z_u = u + i v, Z_q = q - i p, Z_n = n_x + i n_y with n the downward vertical in body axes).
In a non-rolling frame (s' = s + i Omega, s the body-axis exponent) they obey the planar pair of
physics.md section 5 with one change, the gyroscopic term of the axial angular momentum
I_zz Omega:

    (a1 s' + a0) Z_u + (b2 s'^2 + b1 s' + b0) Theta = 0
    (c1 s' + c0) Z_u + (d2 s'^2 + (d1 - i Omega I_zz) s' + d0) Theta = 0,   Theta = -Z_n

so the characteristic polynomial is the planar cubic A3 s'^3 + A2 s'^2 + A1 s' + A0 plus
-i Omega I_zz s' (a1 s' + a0), with complex coefficients: its three roots are the exponents of the
complex tilt zeta = e_x + i e_y of the axis in the earth frame (a root with Im > 0 whirls
counter-clockwise about the earth z (down) axis, i.e. clockwise seen from above). Without spin
they are the planar cubic's roots (the conjugate pair gives the two whirl directions, which
superpose to the planar oscillation in either transverse plane). With the time lag, the N terms
carry exp(-s' tau) (the lag acts in the non-rolling frame), approximated by a Pade [n/n] as in
:mod:`.stability`, and the three dominant roots are followed from tau = 0 by continuation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.model.system import Derived, System
from parachute_ros.core.stability.linearize import lag_polynomial, track_roots
from parachute_ros.core.stability.margins import PaperCubic

CArray = NDArray[np.complex128]
Array = NDArray[np.float64]


def mass_matrix3d(d: Derived, *, izz: float, k11: float | None = None, k33: float | None = None) -> Array:
    """6x6 mass matrix (body + apparent mass) about O for (u, v, w, p, q, r); SI.

    ``k11``/``k33`` replace the reference coefficients of ``d`` when given.
    """
    vol = d.Vol
    a11 = d.a11 if k11 is None else k11 * d.rho * vol
    a33 = d.a33 if k33 is None else k33 * d.rho * vol
    s = d.m * d.z_s + a11 * d.z_a
    i_o = d.Iyy + d.m * d.z_s**2 + a11 * d.z_a**2 + d.a55
    mm = np.zeros((6, 6))
    mm[0, 0] = mm[1, 1] = d.m + a11
    mm[2, 2] = d.m + a33
    mm[3, 3] = mm[4, 4] = i_o
    mm[5, 5] = izz
    mm[0, 4] = mm[4, 0] = s
    mm[1, 3] = mm[3, 1] = -s
    return mm


def coning_polynomials(d: Derived, *, izz: float, spin_rad_s: float) -> tuple[CArray, CArray, float]:
    """(K0, K1, N): the coning characteristic polynomial in s' is K0 + N K1 (highest first)."""
    c = PaperCubic.from_derived(d)
    n = c.a0

    def det(nn: float) -> CArray:
        a = np.array([c.a1, nn], dtype=complex)
        b = np.array([c.b2, c.b1 - n * d.z_c + nn * d.z_c, c.b0], dtype=complex)
        cc = np.array([c.c1, c.c0 - n * d.z_c + nn * d.z_c], dtype=complex)
        dd = np.array([c.d2, c.d1 - n * d.z_c**2 + nn * d.z_c**2 - 1j * spin_rad_s * izz, c.d0], dtype=complex)
        out: CArray = np.polysub(np.polymul(a, dd), np.polymul(cc, b))
        return out

    k0 = det(0.0)
    k1: CArray = np.asarray(np.polysub(det(1.0), k0), dtype=complex)
    return k0, k1, n


def coning_roots(system: System, *, spin_rad_s: float, altitude_m: float = 0.0, tau_s: float | None = None,
                 pade_order: int = 3) -> CArray:
    """The three roots s' (1/s, non-rolling frame) of the linearised coning motion.

    ``spin_rad_s``: body rate r about the downward model z axis (rad/s); ``tau_s`` defaults to
    the system's time lag.
    """
    d = system.derived(altitude_m=altitude_m)
    tau = system.time_lag_s if tau_s is None else tau_s
    k0, k1, n = coning_polynomials(d, izz=system.izz, spin_rad_s=spin_rad_s)
    base = np.roots(np.polyadd(k0, n * k1)).astype(complex)
    if tau <= 0.0:
        return base

    def roots_at(t: float) -> CArray:
        # lag_polynomial's arithmetic is the same for complex coefficients
        poly = lag_polynomial(k0, k1, np.array([n]), tau_s=t, pade_order=pade_order)[0]  # type: ignore[arg-type]
        return np.roots(poly).astype(complex)

    return track_roots(roots_at, base, tau)


def axis_tilt_signal(result_columns: dict[str, Array]) -> CArray:
    """Complex tilt zeta = e_x + i e_y of the symmetry axis (body z) in the earth frame E (x east,
    y south), from the ENU orientation columns of :func:`.simulate3d.simulate3d`."""
    x, y, z, w = (result_columns[f"orientation_{k}"] for k in ("x", "y", "z", "w"))
    # store z axis (up along the axis) in ENU: third column of R(q); body z = -S z
    ex_enu = 2.0 * (x * z + w * y)
    ey_enu = 2.0 * (y * z - w * x)
    out: CArray = -ex_enu + 1j * ey_enu  # E x = ENU x, E y = -ENU y; body z = -store z
    return out


def fit_modes(t: Array, z: CArray, n_modes: int) -> CArray:
    """Exponents s_k (1/s) of z(t) ~ sum_k c_k exp(s_k t) on a uniform grid: matrix pencil, then
    refined by nonlinear least squares on the complex residual."""
    from scipy.optimize import least_squares

    dt = float(t[1] - t[0])
    n = z.size
    rows = n // 2
    hank = np.array([z[i:i + n - rows] for i in range(rows)])
    _, _, vh = np.linalg.svd(hank, full_matrices=False)
    v = vh[:n_modes].conj().T
    lam = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    s0 = np.log(lam.astype(complex)) / dt
    tt = t - t[0]

    def amplitudes(s: CArray) -> CArray:
        basis = np.exp(np.outer(tt, s))
        return np.asarray(np.linalg.lstsq(basis, z, rcond=None)[0], dtype=complex)

    def residual(x: Array) -> Array:
        s = x[:n_modes] + 1j * x[n_modes:]
        r = np.exp(np.outer(tt, s)) @ amplitudes(s) - z
        return np.concatenate([r.real, r.imag])

    sol = least_squares(residual, np.concatenate([s0.real, s0.imag]), xtol=1e-12, ftol=1e-12)
    out: CArray = np.asarray(sol.x[:n_modes] + 1j * sol.x[n_modes:], dtype=complex)
    return out


def simulated_coning(system: System, *, spin_dps: float, duration_s: float,
                     tilt_deg: float) -> tuple[CArray, CArray]:
    """(predicted, fitted) whirl-mode exponents of a small coning motion (1/s).

    A nonlinear 3-D run from 1000 m (no ground) released with ``tilt_deg`` in the plane,
    half of it out of the plane and ``spin_dps`` about the store's upward axis; the complex axis
    tilt is fitted by three exponentials (:func:`fit_modes`) and each oscillatory predicted root
    (:func:`coning_roots` at the mean altitude of the run, the density being frozen in the linear
    model) is paired with the nearest fitted one.
    """
    from parachute_ros.core.simulation.simulate import SimulationOptions
    from parachute_ros.core.simulation.simulate3d import Options3D, simulate3d

    res = simulate3d(system, SimulationOptions(duration_s=duration_s, initial_pitch_deg=tilt_deg, rtol=1e-10,
                                               atol=1e-10, ground_altitude_m=None, output_dt_s=0.02),
                     Options3D(spin_rate_dps=spin_dps, coning_deg=0.5 * tilt_deg))
    pred = coning_roots(system, spin_rad_s=-np.radians(spin_dps), altitude_m=float(np.mean(res["altitude"])))
    fit = fit_modes(res["t"], axis_tilt_signal(res.columns), 3)
    lams = np.array([z for z in pred if abs(z.imag) > 0.1], dtype=complex)
    got = np.array([fit[np.argmin(np.abs(fit - lam))] for lam in lams], dtype=complex)
    return lams, got
