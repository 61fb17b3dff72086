"""Linear stability (docs/model.md §5; §8 checks 2, 4, 5, 6): cubic, linearization, Routh, slopes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from parachute_ros.core.model.system import load_system
from parachute_ros.core.stability.cubic import (
    CubicInputs,
    critical_cn_alpha,
    cubic_coefficients,
    polynomial_roots,
    sweep_k33_cn_alpha,
)
from parachute_ros.core.stability.linearize import find_trim, linearize, munk_residual
from parachute_ros.core.stability.margins import PaperCubic, analyze, routh_hurwitz

PRESETS = ("hemispherical", "flat_circular", "cruciform_2to1", "cruciform_4to1", "ringslot", "default")
CN_BASE = {  # the shipped tables, scaled in the property test
    "cruciform_4to1": [0, 0.085, 0.165, 0.235, 0.29, 0.33, 0.36, 0.375, 0.385, 0.375, 0.35, 0.28, 0.2],
    "ringslot": [0, 0.04, 0.08, 0.118, 0.153, 0.185, 0.22, 0.25, 0.29, 0.3, 0.29, 0.24, 0.15],
}


def matched_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between two root sets, each root of a paired with its nearest in b."""
    rest = list(b)
    worst = 0.0
    for z in a:
        j = int(np.argmin([abs(z - y) for y in rest]))
        worst = max(worst, abs(z - rest.pop(j)))
    return worst


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("h", [0.0, 3000.0])
def test_cubic_roots_equal_the_numerically_linearized_eigenvalues(name: str, h: float) -> None:
    s = load_system(name)
    r = analyze(s, altitude_m=h)
    assert r.trim.alpha_rad == 0.0  # every preset trims at alpha = 0 in the full model (see below)
    vals = np.linalg.eigvals(linearize(s, r.trim).jacobian)
    expected = np.concatenate([r.cubic_roots, [r.heave_eigenvalue]])
    scale = float(np.max(np.abs(expected)))
    assert matched_distance(vals, expected) < 1e-7 * scale
    assert r.linearization_agrees and r.max_deviation < 1e-7


@pytest.mark.parametrize("name", ["hemispherical", "cruciform_4to1"])
def test_heave_eigenvalue_formula(name: str) -> None:
    d = load_system(name).derived(altitude_m=1000.0)
    r = analyze(load_system(name), altitude_m=1000.0)
    assert r.heave_eigenvalue.real == pytest.approx(-2 * d.m * d.g / (d.V0 * (d.m + d.a33)), rel=1e-12)
    assert r.linearized_heave.real == pytest.approx(r.heave_eigenvalue.real, rel=1e-8)


@settings(max_examples=30, deadline=None)
@given(base=st.sampled_from(sorted(CN_BASE)), scale=st.floats(0.2, 3.0), store=st.floats(15.0, 250.0),
       diameter=st.floats(3.0, 10.0), extra_lines=st.floats(0.5, 8.0), k11=st.floats(0.3, 2.5),
       k33=st.floats(0.3, 3.0), k55=st.floats(0.0, 1.0), cp=st.floats(-1.0, 0.5),
       za=st.floats(-1.0, 1.0), inertia=st.floats(0.0, 20.0), origin=st.floats(-3.0, 9.0),
       h=st.floats(0.0, 8000.0))
def test_cubic_equals_linearization_for_random_admissible_systems(
        base: str, scale: float, store: float, diameter: float, extra_lines: float, k11: float,
        k33: float, k55: float, cp: float, za: float, inertia: float, origin: float, h: float) -> None:
    over: dict[str, Any] = {
        "canopy.aero.CN": [scale * c for c in CN_BASE[base]], "store.mass_kg": store,
        "canopy.diameter_m": diameter, "lines.length_m": diameter / 2 + extra_lines,
        "apparent_mass.k11": k11, "apparent_mass.k33": k33, "apparent_mass.k55": k55,
        "canopy.cp_offset_m": cp, "canopy.apparent_mass_offset_m": za, "store.inertia_kg_m2": inertia,
        "origin_m": origin}
    s = load_system(base, overrides=over)
    r = analyze(s, altitude_m=h)
    assume(r.trim.alpha_rad == 0.0)
    scale_l = r.derived.V0 / r.derived.L
    vals = np.linalg.eigvals(linearize(s, r.trim).jacobian)
    expected = np.concatenate([r.cubic_roots, [r.heave_eigenvalue]])
    assert matched_distance(vals, expected) < 1e-6 * (float(np.max(np.abs(expected))) + scale_l)
    assert r.linearization_agrees
    # Routh verdict == sign of the real parts, and the vectorised path equals the scalar one
    assert r.routh.stable == bool(np.all(r.cubic_roots.real < 0.0))
    batched = polynomial_roots(cubic_coefficients(CubicInputs.from_derived(r.derived), r.derived.CN_alpha))
    assert matched_distance(batched, r.cubic_roots) < 1e-9 * float(np.max(np.abs(r.cubic_roots)))


@pytest.mark.parametrize("name", ["cruciform_4to1", "hemispherical", "ringslot"])
def test_moving_the_origin_leaves_the_roots_unchanged(name: str) -> None:
    s = load_system(name)
    ref = analyze(s, altitude_m=500.0)
    for origin in (-2.0, 3.0, 7.5):
        moved = analyze(s.with_origin(origin), altitude_m=500.0)
        assert moved.derived.z_s - moved.derived.z_c == pytest.approx(ref.derived.z_s - ref.derived.z_c)
        assert matched_distance(moved.eigenvalues, ref.eigenvalues) < 1e-9
        assert matched_distance(moved.linearized_pitch, ref.linearized_pitch) < 1e-7
        assert moved.critical_cn_alpha == pytest.approx(ref.critical_cn_alpha, rel=1e-9)


def test_cubic_table_matches_the_closed_forms() -> None:
    d = load_system("ringslot", overrides={"origin_m": 2.0, "canopy.cp_offset_m": 0.4}).derived(altitude_m=0.0)
    c = PaperCubic.from_derived(d)
    n = 0.5 * d.rho * d.V0 * d.A * d.CN_alpha
    i_c = d.I_O - 2 * d.S * d.z_c + (d.m + d.a11) * d.z_c**2
    assert c.A[1] == pytest.approx(n * i_c, rel=1e-12)  # A2 = N I_c: CN_alpha <= 0 -> A2 <= 0
    assert c.A[3] == pytest.approx(d.m * d.g * (n * (d.z_s - d.z_c) - (d.a11 - d.a33) * d.V0), rel=1e-12)
    assert np.allclose(cubic_coefficients(CubicInputs.from_derived(d), d.CN_alpha), c.A, rtol=1e-12, atol=0)


@settings(max_examples=40, deadline=None)
@given(cn=st.floats(-3.0, 0.0), k11=st.floats(0.3, 3.0), k33=st.floats(0.3, 3.0),
       store=st.floats(15.0, 250.0), origin=st.floats(-3.0, 9.0))
def test_non_positive_cn_alpha_is_never_dynamically_stable(cn: float, k11: float, k33: float,
                                                            store: float, origin: float) -> None:
    s = load_system("cruciform_2to1", overrides={"apparent_mass.k11": k11, "apparent_mass.k33": k33,
                                                 "store.mass_kg": store, "origin_m": origin})
    d = s.derived()
    cubic = PaperCubic.from_derived(d, cn_alpha=cn)
    roots = cubic.roots()
    assert float(np.max(roots.real)) >= -1e-9 * float(np.max(np.abs(roots)))
    assert not routh_hurwitz(np.array(cubic.A), polynomial="cubic").stable


@settings(max_examples=60, deadline=None)
@given(cn=st.floats(-1.0, 5.0), k11=st.floats(0.3, 3.0), k33=st.floats(0.3, 3.0),
       tau=st.sampled_from([0.0, 0.1, 0.3]))
def test_routh_verdict_equals_the_sign_of_the_root_real_parts(cn: float, k11: float, k33: float,
                                                              tau: float) -> None:
    from parachute_ros.core.stability.cubic import split_coefficients
    from parachute_ros.core.stability.linearize import lag_polynomial

    d = load_system("ringslot", overrides={"apparent_mass.k11": k11, "apparent_mass.k33": k33}).derived()
    k0, k1 = split_coefficients(CubicInputs.from_derived(d))
    poly = lag_polynomial(k0, k1, np.array([0.5 * d.rho * d.V0 * d.A * cn]), tau_s=tau, pade_order=3)[0]
    roots = np.roots(poly)
    assume(float(np.min(np.abs(roots.real))) > 1e-6)  # away from the boundary itself
    assert routh_hurwitz(poly, polynomial="p").stable == bool(np.all(roots.real < 0.0))


def test_critical_cn_alpha_is_positive_with_the_papers_constant_apparent_mass() -> None:
    # docs/model.md §8 check 6: k11 = 1.3, k33 = 2.0 -> the critical slope is > 0 (paper: 0.32)
    for name in ("hemispherical", "cruciform_2to1", "cruciform_4to1", "ringslot"):
        s = load_system(name, overrides={"apparent_mass.k11": 1.3, "apparent_mass.k33": 2.0})
        crit, upper = critical_cn_alpha(s.derived())
        assert crit is not None and 0.2 < crit < 0.4 and upper is None
        d = s.derived()
        below = PaperCubic.from_derived(d, cn_alpha=0.98 * crit).roots()
        above = PaperCubic.from_derived(d, cn_alpha=1.02 * crit).roots()
        assert np.max(below.real) > 0.0 > np.max(above.real)


def test_critical_cn_alpha_is_the_root_of_the_hurwitz_quadratic() -> None:
    d = load_system("cruciform_4to1").derived()
    p = CubicInputs.from_derived(d)
    # A2 A1 - A3 A0 is quadratic in CN_alpha; its positive root is the stability boundary
    c = np.array([0.0, 1.0, 2.0])
    a = cubic_coefficients(p, c)
    h = a[:, 1] * a[:, 2] - a[:, 0] * a[:, 3]
    quad = np.polyfit(c, h, 2)
    exact = max(np.roots(quad).real)
    crit, _ = critical_cn_alpha(d)
    assert crit == pytest.approx(exact, rel=1e-9)


def test_more_stable_at_5_km_than_at_sea_level() -> None:
    # paper, Sec. IV / Fig. 10; in this model: larger damping rate and ratio, lower critical slope
    for name in ("cruciform_2to1", "cruciform_4to1", "ringslot"):
        s = load_system(name)
        low, high = analyze(s, altitude_m=0.0), analyze(s, altitude_m=5000.0)
        assert low.mode is not None and high.mode is not None
        assert high.mode.damping_rate > low.mode.damping_rate > 0.0
        assert high.mode.damping_ratio > low.mode.damping_ratio
        assert high.critical_cn_alpha is not None and low.critical_cn_alpha is not None
        assert high.critical_cn_alpha < low.critical_cn_alpha
    # the statically unstable-slope canopies (CN_alpha(0) < 0) diverge faster at altitude
    hemi = load_system("hemispherical")
    low, high = analyze(hemi, altitude_m=0.0), analyze(hemi, altitude_m=5000.0)
    assert low.mode is not None and high.mode is not None
    assert high.mode.damping_rate < low.mode.damping_rate < 0.0


def test_vectorised_sweep_equals_the_scalar_path() -> None:
    s = load_system("cruciform_2to1")
    d = s.derived(altitude_m=2000.0)
    k33 = np.linspace(1.0, 3.0, 7)
    cn = np.linspace(-0.5, 3.0, 11)
    grid = sweep_k33_cn_alpha(d, k33, cn)
    assert grid.shape == (7, 11, 3)
    for i, k in enumerate(k33):
        dk = load_system("cruciform_2to1", overrides={"apparent_mass.k33": float(k)}).derived(altitude_m=2000.0)
        for j, c in enumerate(cn):
            scalar = PaperCubic.from_derived(dk, cn_alpha=float(c)).roots()
            assert matched_distance(grid[i, j], scalar) < 1e-9 * (1.0 + float(np.max(np.abs(scalar))))


def test_solid_canopy_cn_zero_angle_is_no_equilibrium_when_a33_exceeds_a11() -> None:
    s = load_system("hemispherical")  # CN = 0 at 12 deg, k11 = 1.3 < k33 = 2.0
    trim = find_trim(s, altitude_m=0.0)
    assert trim.alpha_rad == 0.0 and trim.glide_alphas_rad == ()
    assert trim.alpha_zero_static_margin > 0.0  # the Munk moment makes alpha = 0 statically stable
    assert munk_residual(s, math.radians(12.0)) > 0.1  # rad/s^2: not an equilibrium


def test_with_equal_apparent_masses_the_solid_canopy_glides_at_its_cn_zero_angle() -> None:
    s = load_system("hemispherical", overrides={"apparent_mass.k11": 2.0, "apparent_mass.k33": 2.0})
    r = analyze(s, altitude_m=0.0)
    t = r.trim
    assert math.degrees(t.alpha_rad) == pytest.approx(12.0, abs=1e-6)
    assert abs(t.theta_rad) < 1e-9
    d = s.derived(alpha_rad=t.alpha_rad)
    assert 0.5 * d.rho * t.V0**2 * d.A * d.CT0 == pytest.approx(d.m * d.g, rel=1e-9)
    assert (t.u, t.w) == pytest.approx((t.V0 * math.sin(t.alpha_rad), t.V0 * math.cos(t.alpha_rad)))
    # eigenvalues from the full linearization; the alpha = 0 cubic at the trim slope only approximates
    assert r.eigenvalue_source == "linearization"
    assert not r.linearization_agrees and 1e-4 < r.max_deviation < 0.1
    assert any("linearization of the full model" in n for n in r.notes)
    assert r.routh.stable == bool(np.all(r.all_roots.real < 0.0))


def test_store_drag_breaks_the_cubic_and_the_disagreement_is_reported() -> None:
    s = load_system("cruciform_4to1", overrides={"store.drag_area_m2": 0.5})
    r = analyze(s)
    assert not r.linearization_agrees
    assert any("disagree" in n for n in r.notes)


@pytest.mark.parametrize("order", [1, 2, 4])
def test_pade_lag_polynomial_equals_the_lagged_linearization(order: int) -> None:
    s = load_system("ringslot")
    r = analyze(s, tau_s=0.3, pade_order=order)
    assert r.eigenvalue_source == f"pade{order}_polynomial"
    assert r.linearization_agrees and r.max_deviation < 1e-7
    lin = np.linalg.eigvals(linearize(s, r.trim, tau_s=0.3, pade_order=order).jacobian)
    assert lin.size == 4 + 2 * order
    assert matched_distance(lin, r.all_roots) < 1e-6 * float(np.max(np.abs(r.all_roots)))


def test_time_lag_is_destabilising_and_closes_the_stable_slope_interval() -> None:
    s = load_system("cruciform_4to1")
    free, lagged = analyze(s), analyze(s, tau_s=0.3)
    assert free.mode is not None and lagged.mode is not None
    assert lagged.mode.damping_rate < free.mode.damping_rate
    assert free.critical_cn_alpha is not None and lagged.critical_cn_alpha is not None
    assert lagged.critical_cn_alpha > free.critical_cn_alpha
    assert free.critical_cn_alpha_upper is None and lagged.critical_cn_alpha_upper is not None
    # higher Pade orders converge on the dominant roots
    r6 = analyze(s, tau_s=0.3, pade_order=6)
    assert matched_distance(r6.eigenvalues, lagged.eigenvalues) < 1e-4
