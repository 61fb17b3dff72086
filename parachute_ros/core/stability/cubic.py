"""Cubic of docs/model.md §5: vectorised coefficients and roots, Routh test, critical slope.

Expanding the determinant of the section-5 table gives closed forms (every coefficient is linear
in N = 1/2 rho V0 A CNalpha; the N^2 terms cancel):

    A3 = (m + a11) I_O - S^2
    A2 = N I_c,                       I_c = I_O - 2 S z_c + (m + a11) z_c^2 (inertia about z_c)
    A1 = m g a11 (z_s - z_a) - (a11 - a33)(m + a33) V0^2 + N V0 [m (z_s - z_c) + a11 (z_a - z_c)]
    A0 = m g [N (z_s - z_c) - (a11 - a33) V0]

so A2 <= 0, i.e. no dynamic stability, whenever CNalpha <= 0. These are evaluated here for
arrays that broadcast against each other; the scalar path in :mod:`.stability` builds the a1..d0
table instead, and a test checks that both give the same roots. Roots of a batch are the
eigenvalues of companion matrices (``numpy.linalg.eigvals`` on an (..., 3, 3) stack), sorted by
descending real part, then descending imaginary part. :func:`critical_cn_alpha` scans CNalpha with
this batched path (optionally with a Pade-lagged N) and refines with Brent's method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from parachute_ros.core.model.system import Derived
from parachute_ros.core.stability.linearize import lag_polynomial

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
CN_ALPHA_SEARCH_MAX = 20.0  # 1/rad, upper end of the critical-slope search


@dataclass(frozen=True)
class CubicInputs:
    """Parameters of the cubic (SI; z from one origin on the axis, positive towards the store)."""

    m: ArrayLike  # kg
    a11: ArrayLike  # kg
    a33: ArrayLike  # kg
    S: ArrayLike  # kg m, m z_s + a11 z_a
    I_O: ArrayLike  # kg m^2, about the origin
    z_s: ArrayLike  # m
    z_c: ArrayLike  # m
    z_a: ArrayLike  # m
    V0: ArrayLike  # m/s
    g: ArrayLike  # m/s^2
    half_rho_v_a: ArrayLike  # kg/s, N per unit CNalpha: 1/2 rho V0 A

    @classmethod
    def from_derived(cls, d: Derived) -> CubicInputs:
        return cls(m=d.m, a11=d.a11, a33=d.a33, S=d.S, I_O=d.I_O, z_s=d.z_s, z_c=d.z_c, z_a=d.z_a,
                   V0=d.V0, g=d.g, half_rho_v_a=0.5 * d.rho * d.V0 * d.A)

    def with_k(self, d: Derived, *, k11: ArrayLike | None = None,
               k33: ArrayLike | None = None) -> CubicInputs:
        """Replace k11 and/or k33 (arrays allowed) keeping the rest of ``d``; S, I_O follow a11."""
        a11 = np.asarray(d.a11 if k11 is None else np.asarray(k11) * d.rho * d.Vol, dtype=float)
        a33 = np.asarray(d.a33 if k33 is None else np.asarray(k33) * d.rho * d.Vol, dtype=float)
        s = d.m * d.z_s + a11 * d.z_a
        i_o = d.Iyy + d.m * d.z_s**2 + a11 * d.z_a**2 + d.a55
        return CubicInputs(m=d.m, a11=a11, a33=a33, S=s, I_O=i_o, z_s=d.z_s, z_c=d.z_c, z_a=d.z_a,
                           V0=d.V0, g=d.g, half_rho_v_a=0.5 * d.rho * d.V0 * d.A)


def split_coefficients(p: CubicInputs) -> tuple[Array, Array]:
    """(K0, K1), each stacked [A3, A2, A1, A0] along the last axis, with A(N) = K0 + N K1."""
    m, a11, a33, s, i_o, zs, zc, za, v0, g = (np.asarray(x, dtype=float) for x in (
        p.m, p.a11, p.a33, p.S, p.I_O, p.z_s, p.z_c, p.z_a, p.V0, p.g))
    a3 = (m + a11) * i_o - s * s
    i_c = i_o - 2.0 * s * zc + (m + a11) * zc * zc
    a1_0 = m * g * a11 * (zs - za) - (a11 - a33) * (m + a33) * v0 * v0
    a1_n = v0 * (m * (zs - zc) + a11 * (za - zc))
    a0_0 = -m * g * (a11 - a33) * v0
    a0_n = m * g * (zs - zc)
    zero = np.zeros_like(a3)
    k0 = np.stack(np.broadcast_arrays(a3, zero, a1_0, a0_0), axis=-1)
    k1 = np.stack(np.broadcast_arrays(zero, i_c, a1_n, a0_n), axis=-1)
    return k0, k1


def cubic_coefficients(p: CubicInputs, cn_alpha: ArrayLike) -> Array:
    """[A3, A2, A1, A0] along the last axis for CNalpha (1/rad) broadcast against ``p``."""
    k0, k1 = split_coefficients(p)
    n = np.asarray(p.half_rho_v_a, dtype=float) * np.asarray(cn_alpha, dtype=float)
    out: Array = k0 + n[..., None] * k1
    return out


def polynomial_roots(coeffs: ArrayLike) -> CArray:
    """Roots of polynomials with coefficients (highest first) along the last axis, batched.

    Leading coefficients must be non-zero. Sorted by descending real part, then imaginary part.
    """
    c = np.asarray(coeffs, dtype=float)
    deg = c.shape[-1] - 1
    batch = c.shape[:-1]
    comp = np.zeros((*batch, deg, deg))
    comp[..., 0, :] = -c[..., 1:] / c[..., :1]
    if deg > 1:
        idx = np.arange(deg - 1)
        comp[..., idx + 1, idx] = 1.0
    r = np.linalg.eigvals(comp).astype(complex)
    return sort_roots(r)


def sort_roots(r: CArray) -> CArray:
    """Sort along the last axis by descending real part, ties by descending imaginary part."""
    order = np.lexsort((-r.imag, -r.real), axis=-1)
    return np.take_along_axis(r, order, axis=-1)


def sweep_k33_cn_alpha(d: Derived, k33: ArrayLike, cn_alpha: ArrayLike) -> CArray:
    """Cubic roots on the grid k33 x CNalpha (shape (len(k33), len(CNalpha), 3)).

    ``d`` supplies every other parameter (its V0 and density): a33 = k33 rho Vol.
    """
    k = np.asarray(k33, dtype=float)[:, None]
    c = np.asarray(cn_alpha, dtype=float)[None, :]
    return polynomial_roots(cubic_coefficients(CubicInputs.from_derived(d).with_k(d, k33=k), c))


def sweep_cn_alpha(p: CubicInputs, cn_alpha: ArrayLike) -> CArray:
    """Cubic roots for each CNalpha (shape (len(CNalpha), 3))."""
    return polynomial_roots(cubic_coefficients(p, np.asarray(cn_alpha, dtype=float)))


@dataclass(frozen=True)
class Routh:
    stable: bool
    margins: dict[str, float]  # every entry > 0 <=> all roots in the open left half plane
    polynomial: str
    coefficients: list[float]  # highest power first


def routh_hurwitz(coeffs: Array, *, polynomial: str) -> Routh:
    """Routh test. For a cubic the margins are A3..A0 and A2 A1 - A3 A0; otherwise the first
    column of the Routh array (normalised to a positive leading coefficient)."""
    c = np.asarray(coeffs, dtype=float)
    c = c if c[0] > 0 else -c
    if c.size == 4:
        a3, a2, a1, a0 = (float(x) for x in c)
        margins = {"A3": a3, "A2": a2, "A1": a1, "A0": a0, "A2A1-A3A0": a2 * a1 - a3 * a0}
    else:
        rows = [c[0::2].copy(), np.append(c[1::2], np.zeros(len(c[0::2]) - len(c[1::2])))]
        first = [float(rows[0][0]), float(rows[1][0])]
        for _ in range(c.size - 2):
            r0, r1 = rows[-2], rows[-1]
            if r1[0] == 0.0:
                first.append(0.0)
                break
            nxt = np.append(r0[1:] - r0[0] / r1[0] * r1[1:], 0.0)
            rows.append(nxt)
            first.append(float(nxt[0]))
        margins = {f"routh[{i}]": v for i, v in enumerate(first)}
    stable = all(v > 0.0 for v in margins.values())
    return Routh(stable, margins, polynomial, [float(x) for x in c])


def critical_cn_alpha(d: Derived, *, tau_s: float = 0.0,
                      pade_order: int = 0) -> tuple[float | None, float | None]:
    """(critical, upper) CNalpha (1/rad) of the (Pade-lagged) cubic at ``d`` with CNalpha free.

    ``critical`` is the smallest slope at which every pitch root becomes stable as CNalpha grows
    from 0 (None when no slope up to CN_ALPHA_SEARCH_MAX is stable); ``upper`` the end of that
    stable interval (None when it reaches the search limit, as for the lag-free cubics of the
    presets; a time lag closes the interval from above). Found by a scan of the largest real part
    of all roots (801 slopes) and Brent's method on each bracketing pair."""
    k0, k1 = split_coefficients(CubicInputs.from_derived(d))
    n_per = 0.5 * d.rho * d.V0 * d.A

    def polys(cn: Array) -> Array:
        return lag_polynomial(k0, k1, n_per * cn, tau_s=tau_s, pade_order=pade_order)

    def growth(cn: float) -> float:
        return float(np.max(polynomial_roots(polys(np.array([cn]))).real))

    grid = np.linspace(0.0, CN_ALPHA_SEARCH_MAX, 801)
    stable = np.max(polynomial_roots(polys(grid)).real, axis=-1) < 0.0
    first = np.nonzero(stable)[0]
    if first.size == 0:
        return None, None
    i = int(first[0])
    lower = 0.0 if i == 0 else float(brentq(growth, grid[i - 1], grid[i], xtol=1e-12, rtol=1e-12))
    after = np.nonzero(~stable[i:])[0]
    if after.size == 0:
        return lower, None
    j = i + int(after[0])
    return lower, float(brentq(growth, grid[j - 1], grid[j], xtol=1e-12, rtol=1e-12))
