"""Linear stability of the canopy-store system in the pitch plane (docs/model.md §5).

:func:`analyze` is the one entry point (used by ``parachute-ros stability`` and the ROS node):

1. the trim of the nonlinear model (:func:`.linearize.find_trim`);
2. the paper's cubic: a1..d0 of the section-5 table from :class:`~.system.Derived` at the trim
   angle (N = 1/2 rho V0 A CNalpha), A3..A0, its roots, the heave root
   lambda_w = -rho V0 A CT0 / (m + a33);
3. the numerical linearization of the full model at the trim (:func:`.linearize.linearize`);
4. with a time lag tau (the system's ``time_lag.tau_s`` or the ``tau_s`` argument) N becomes
   N exp(-s tau) ~ N P(s tau)/Q(s tau) (Pade [n/n]); the pitch polynomial is
   Q K0 + N P K1 (degree 3 + n, with A(N) = K0 + N K1) and the heave one (m + a33) s Q + rho V0 A
   CT0 P. The three "dominant" pitch roots are followed by continuation in tau from the lag-free
   roots (the n extra roots come from the approximant).

The cubic is the analysis about alpha = 0. When the system trims there (see
:mod:`.linearize`: with a33 > a11 this includes the shipped solid canopies, whose CN = 0 glide
angle is not an equilibrium of the full model) the cubic's roots and the linearization's
eigenvalues must coincide; the reported eigenvalues are then the cubic's (exact polynomial
algebra), and ``linearization_agrees`` / ``max_deviation`` record the check (a disagreement is
also written to ``notes``). When the system trims at alpha_t != 0 the cubic evaluated with
CT(alpha_t) and dCN/dalpha(alpha_t) is the paper's "slope about the equilibrium angle"
approximation, which neglects the Munk moment, the CT slope and the heave coupling at alpha_t: the
reported eigenvalues are then the linearization's, Routh-Hurwitz is applied to the characteristic
polynomial of the linearization, and the deviation from the cubic is reported in ``notes``.
The critical CNalpha is always from the (Pade-lagged) cubic with CNalpha as a free parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import Derived, System
from parachute_ros.core.stability.cubic import (
    CN_ALPHA_SEARCH_MAX,
    CubicInputs,
    Routh,
    critical_cn_alpha,
    routh_hurwitz,
    sort_roots,
    split_coefficients,
)
from parachute_ros.core.stability.linearize import (
    FD_RELATIVE_STEP,
    Trim,
    cn_zero_angles,
    find_trim,
    heave_index,
    lag_polynomial,
    linearize,
    munk_residual,
    track_roots,
)

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
AGREEMENT_TOLERANCE = 1e-6  # |lambda_lin - lambda_cubic| / (|lambda_cubic| + V0 / L)
DERIVED_KEYS = ("m", "Iyy", "z_s", "z_c", "z_a", "a11", "a33", "a55", "rho", "A", "CT0",
                "CN_alpha", "g", "S", "I_O", "k11", "k33", "k55", "V0", "L", "D")


@dataclass(frozen=True)
class PaperCubic:
    """The section-5 table (SI): (a1 s + a0) U + (b2 s^2 + b1 s + b0) Theta = 0, etc."""

    a1: float
    a0: float
    b2: float
    b1: float
    b0: float
    c1: float
    c0: float
    d2: float
    d1: float
    d0: float

    @classmethod
    def from_derived(cls, d: Derived, *, cn_alpha: float | None = None) -> PaperCubic:
        """Table at ``d``; ``cn_alpha`` (1/rad) replaces d.CN_alpha when given."""
        slope = d.CN_alpha if cn_alpha is None else cn_alpha
        n = 0.5 * d.rho * d.V0 * d.A * slope
        return cls(a1=d.m + d.a11, a0=n, b2=d.S, b1=(d.m + d.a33) * d.V0 + n * d.z_c, b0=d.m * d.g,
                   c1=d.S, c0=(d.a11 - d.a33) * d.V0 + n * d.z_c, d2=d.I_O,
                   d1=d.S * d.V0 + n * d.z_c**2, d0=d.m * d.g * d.z_s)

    @property
    def A(self) -> tuple[float, float, float, float]:
        """(A3, A2, A1, A0)."""
        return (self.a1 * self.d2 - self.c1 * self.b2,
                self.a1 * self.d1 + self.a0 * self.d2 - self.c1 * self.b1 - self.c0 * self.b2,
                self.a1 * self.d0 + self.a0 * self.d1 - self.c1 * self.b0 - self.c0 * self.b1,
                self.a0 * self.d0 - self.c0 * self.b0)

    def roots(self) -> CArray:
        return sort_roots(np.roots(np.array(self.A)).astype(complex))


@dataclass(frozen=True)
class Mode:
    damping_rate: float  # 1/s, -Re(lambda) of the oscillatory pair (> 0: decaying)
    damping_ratio: float  # -Re/|lambda|
    frequency_rad_s: float  # Im(lambda)
    period_s: float


def oscillatory_mode(roots: CArray) -> Mode | None:
    """The complex pair with the largest real part (None when all roots are real)."""
    pairs = [r for r in roots if r.imag > 1e-9 * (1.0 + abs(r))]
    if not pairs:
        return None
    r = max(pairs, key=lambda z: z.real)
    return Mode(-r.real, -r.real / abs(r), r.imag, 2.0 * math.pi / r.imag)


def _match(a: CArray, b: CArray) -> float:
    """Largest distance between two root sets paired greedily (nearest first)."""
    rest = list(b)
    worst = 0.0
    for z in a:
        j = int(np.argmin([abs(z - y) for y in rest]))
        worst = max(worst, abs(z - rest.pop(j)))
    return worst


@dataclass
class StabilityResult:
    system: str
    altitude_m: float
    trim: Trim
    derived: Derived
    cubic: PaperCubic
    cubic_roots: CArray
    eigenvalues: CArray  # three pitch-plane roots of the analysed model
    eigenvalue_source: str
    heave_eigenvalue: complex
    linearized_pitch: CArray
    linearized_heave: complex
    routh: Routh
    mode: Mode | None
    critical_cn_alpha: float | None  # 1/rad, lower end of the stable CNalpha interval
    critical_cn_alpha_upper: float | None  # 1/rad, its upper end (None: open up to the search limit)
    tau_s: float
    pade_order: int
    linearization_agrees: bool
    max_deviation: float  # relative, see AGREEMENT_TOLERANCE
    all_roots: CArray  # every root of the analysed (Pade) model, incl. approximant roots
    notes: list[str] = field(default_factory=list)

    @property
    def stable(self) -> bool:
        return bool(np.all(self.all_roots.real < 0.0))

    def to_json_dict(self) -> dict[str, Any]:
        """The object ``parachute-ros stability --json`` prints (NaN/inf as None)."""
        d, t, m = self.derived, self.trim, self.mode
        ev = [[float(z.real), float(z.imag)] for z in self.eigenvalues]
        out: dict[str, Any] = {
            "system": self.system, "altitude_m": self.altitude_m,
            "equilibrium": {"V0": t.V0, "alpha_trim_rad": t.alpha_rad, "theta_trim_rad": t.theta_rad,
                            "u": t.u, "w": t.w, "glide_alphas_rad": list(t.glide_alphas_rad),
                            "alpha_zero_static_margin": t.alpha_zero_static_margin},
            "derived": {k: getattr(d, k) for k in DERIVED_KEYS},
            "coefficients": dict(self.cubic.__dict__),
            "cubic": list(self.cubic.A),
            "cubic_roots": [[float(z.real), float(z.imag)] for z in self.cubic_roots],
            "eigenvalues": ev, "eigenvalue_source": self.eigenvalue_source,
            "heave_eigenvalue": float(self.heave_eigenvalue.real),
            "damping_ratio": m.damping_ratio if m else None,
            "damping_rate": m.damping_rate if m else None,
            "frequency_rad_s": m.frequency_rad_s if m else None,
            "period_s": m.period_s if m else None,
            "stable": self.stable,
            "routh_hurwitz": {"stable": self.routh.stable, "margins": self.routh.margins,
                              "polynomial": self.routh.polynomial,
                              "coefficients": self.routh.coefficients},
            "critical_CN_alpha": self.critical_cn_alpha,
            "critical_CN_alpha_upper": self.critical_cn_alpha_upper,
            "time_lag_s": self.tau_s, "pade_order": self.pade_order,
            "linearization": {
                "eigenvalues": [[float(z.real), float(z.imag)] for z in self.linearized_pitch],
                "heave_eigenvalue": float(self.linearized_heave.real),
                "relative_step": FD_RELATIVE_STEP, "max_deviation": self.max_deviation},
            "linearization_agrees": self.linearization_agrees,
            "notes": list(self.notes),
        }
        clean: dict[str, Any] = _finite(out)
        return clean


def _finite(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _polynomial_model(d: Derived, tau: float, order: int) -> tuple[Array, Array]:
    """(pitch, heave) characteristic polynomials of the alpha = 0 analysis, Pade-lagged."""
    k0, k1 = split_coefficients(CubicInputs.from_derived(d))
    n0 = 0.5 * d.rho * d.V0 * d.A * d.CN_alpha
    pitch = lag_polynomial(k0, k1, np.array([n0]), tau_s=tau, pade_order=order)[0]
    heave = lag_polynomial(np.array([d.m + d.a33, 0.0]), np.array([1.0]),
                           np.array([d.rho * d.V0 * d.A * d.CT0]), tau_s=tau, pade_order=order)[0]
    return pitch, heave


def _roots_of(polys: tuple[Array, Array]) -> CArray:
    return np.concatenate([np.roots(polys[0]), np.roots(polys[1])]).astype(complex)


def analyze(system: System, *, altitude_m: float = 0.0, pade_order: int = 3,
            tau_s: float | None = None) -> StabilityResult:
    """Trim, cubic, linearization, Routh-Hurwitz, mode and critical CNalpha.

    ``altitude_m`` (m MSL) is where the air density is taken and frozen (the model evaluates it at
    the canopy point, so this is the canopy's altitude). ``tau_s`` (s) overrides the system's time
    lag; ``pade_order`` is the order of the [n/n] approximant used when the lag is > 0."""
    tau = system.time_lag_s if tau_s is None else float(tau_s)
    if not (math.isfinite(tau) and 0.0 <= tau <= 5.0):
        raise ConfigError(f"time_lag_s: must be within [0, 5] s, got {tau!r}")
    order = pade_order if tau > 0.0 else 0
    if order == 0 and tau > 0.0:
        raise ConfigError(f"pade_order: a time lag of {tau:g} s needs an order >= 1, got {pade_order!r}")
    trim = find_trim(system, altitude_m=altitude_m)
    d = system.derived(altitude_m=altitude_m, alpha_rad=trim.alpha_rad)
    cubic = PaperCubic.from_derived(d)
    c_roots = cubic.roots()
    lam_w = -d.rho * d.V0 * d.A * d.CT0 / (d.m + d.a33)
    # -- polynomial (alpha = 0) model, followed from tau = 0 when lagged
    base = np.concatenate([c_roots, [lam_w]]).astype(complex)
    poly_all = _roots_of(_polynomial_model(d, tau, order))
    poly = track_roots(lambda s: _roots_of(_polynomial_model(d, s, order)), base, tau) if order else base
    # -- numerical linearization of the full model
    lin0 = linearize(system, trim)
    vals0, vecs0 = lin0.eigen()
    ih = heave_index(vals0, vecs0, trim, system.line_length_m)
    lin_model = linearize(system, trim, tau_s=tau, pade_order=order) if order else lin0
    lin_all = lin_model.eigen()[0]
    lin = track_roots(lambda s: linearize(system, trim, tau_s=s, pade_order=order).eigen()[0],
                      vals0, tau) if order else vals0
    lin_pitch, lin_heave = sort_roots(np.delete(lin, ih)), complex(lin[ih])
    poly_pitch, poly_heave = sort_roots(poly[:3]), complex(poly[3])
    dev = max(_match(poly_pitch, lin_pitch), abs(poly_heave - lin_heave)) / (
        float(np.max(np.abs(poly_pitch))) + d.V0 / d.L)
    agrees = dev <= AGREEMENT_TOLERANCE
    lag_txt = f" with Pade-{order} lag of {tau:g} s" if order else ""
    notes: list[str] = []
    if trim.alpha_rad == 0.0:
        eig, heave, all_roots = poly_pitch, poly_heave, poly_all
        source = f"pade{order}_polynomial" if order else "cubic"
        coeffs = _polynomial_model(d, tau, order)[0]
        routh = routh_hurwitz(coeffs, polynomial=f"pitch cubic (docs/model.md §5){lag_txt}")
        if not agrees:
            notes.append(f"cubic and numerical linearization disagree at alpha = 0: relative "
                         f"deviation {dev:.3g} > {AGREEMENT_TOLERANCE:g}; cubic {_fmt(poly_pitch)}"
                         f", linearization {_fmt(lin_pitch)}")
    else:
        eig, heave, all_roots, source = lin_pitch, lin_heave, lin_all, "linearization"
        routh = routh_hurwitz(np.real(np.poly(lin_model.jacobian)),
                              polynomial=f"characteristic polynomial of the linearization{lag_txt}")
        notes.append(
            f"trim at alpha = {math.degrees(trim.alpha_rad):.3f} deg, theta = "
            f"{math.degrees(trim.theta_rad):.3f} deg: eigenvalues are from the "
            f"linearization of the full model; the alpha = 0 cubic with CT, dCN/dalpha at the trim "
            f"angle gives {_fmt(poly_pitch)} (relative deviation {dev:.3g}, "
            f"{'within' if agrees else 'beyond'} {AGREEMENT_TOLERANCE:g})")
    zeros = cn_zero_angles(system)
    if trim.alpha_rad == 0.0 and zeros:
        glides = ", ".join(f"{math.degrees(a):.3f}" for a in trim.glide_alphas_rad) or "none"
        static = "statically stable" if trim.alpha_zero_static_margin > 0.0 else "statically UNSTABLE"
        notes.append(
            f"CN = 0 at {math.degrees(zeros[0]):.3f} deg, where theta = 0 with q_bar A CT = m g "
            f"leaves a pitch acceleration of {munk_residual(system, zeros[0], altitude_m=altitude_m):.4g}"
            f" rad/s^2 (Munk moment, a11 - a33 = {d.a11 - d.a33:.4g} kg); glide equilibria (deg): "
            f"{glides}; alpha = 0 is {static} (A0/(m g) = {trim.alpha_zero_static_margin:.4g} "
            "kg m/s) and is the trim analysed")
    if system.apparent_mass.variable:
        notes.append(f"apparent mass {system.apparent_mass.label} varies with delta and alpha: the "
                     "cubic uses its steady reference values k(0, 0), the linearization the table")
    if abs(heave.imag) > 1e-9 * (1.0 + abs(heave)):
        notes.append(f"no real eigenvalue: the heave mode is coupled into an oscillation, "
                     f"{heave.real:.5g}{heave.imag:+.5g}j (its real part is reported)")
    mode = oscillatory_mode(eig)
    if mode is None:
        notes.append("no oscillatory pitch pair: damping rate, ratio and period are undefined")
    crit, crit_hi = critical_cn_alpha(d, tau_s=tau, pade_order=order)
    if crit is None:
        notes.append(f"no CN_alpha up to {CN_ALPHA_SEARCH_MAX:g}/rad makes the cubic stable")
    elif crit_hi is not None:
        notes.append(f"the cubic{lag_txt} is stable only for {crit:.4g} < CN_alpha < {crit_hi:.4g}/rad")
    return StabilityResult(
        system=system.name, altitude_m=float(altitude_m), trim=trim, derived=d, cubic=cubic,
        cubic_roots=c_roots, eigenvalues=eig, eigenvalue_source=source, heave_eigenvalue=heave,
        linearized_pitch=lin_pitch, linearized_heave=lin_heave, routh=routh, mode=mode,
        critical_cn_alpha=crit, critical_cn_alpha_upper=crit_hi, tau_s=tau, pade_order=order,
        linearization_agrees=agrees, max_deviation=dev, all_roots=all_roots, notes=notes)


def _fmt(roots: CArray) -> str:
    return "[" + ", ".join(f"{z.real:.5g}{z.imag:+.5g}j" for z in roots) + "]"
