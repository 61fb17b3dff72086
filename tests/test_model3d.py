"""The axisymmetric 3-D model: its planar special case, energy, invariances, linear coning modes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from parachute_ros.core.model import fastpath
from parachute_ros.core.model.dynamics import ModelParams
from parachute_ros.core.model.kernel import pack
from parachute_ros.core.model.kernel3d import N_OUT3, N_WK, accel3, derivatives
from parachute_ros.core.model.system import load_system
from parachute_ros.core.model.wind import WindOptions, wind_series
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate
from parachute_ros.core.simulation.simulate3d import Options3D, initial_state3d, kernel3d_data, simulate3d
from parachute_ros.core.stability.coning import coning_roots, mass_matrix3d, simulated_coning
from parachute_ros.core.stability.margins import analyze

# every system preset; a ``phases:`` file (a flight's list of systems, core/model/system_phases.py) is not one
PRESETS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "config" / "systems").glob("*.yaml")
                 if "phases" not in (yaml.safe_load(p.read_text()) or {}))
TABLE = "apparent_mass={model: table, table: illustrative_hemispherical}"
# identical step sequences: every step is capped at max_step and accepted (loose tolerance), so
# the two integrators differ only by their right-hand sides (DOP853's error at h = 0.01 s is
# far below 1e-9 here)
FIXED = {"rtol": 1e-1, "atol": 1e-1, "max_step_s": 0.01, "output_dt_s": 0.01, "ground_altitude_m": None}
PLANAR_KEYS = ("x_e", "altitude", "u", "w", "q", "u_dot", "w_dot", "q_dot", "delta", "k11", "k33")


# the FIRM subscale drogue (drag area fitted to its log) with tau = 0.3 s is dynamically unstable
# and swings out within the 4 s: the two right-hand sides, equal to 1e-12, then differ by
# rounding amplified to 1.3e-6 m in x_e by 3.1 s (3.7e-8 relative), as two planar runs would
DIVERGES = {("firm_subscale_drogue", "as-is", 0.3)}
CASES = [pytest.param(n, a, t, marks=[pytest.mark.xfail(strict=True, reason="diverging motion amplifies rounding")]
                      if (n, a, t) in DIVERGES else [])
         for n in PRESETS for a in ("as-is", "table") for t in (0.0, 0.3)]


@pytest.mark.parametrize(("name", "am", "tau"), CASES)
def test_planar_initial_conditions_reproduce_the_planar_model(name: str, am: str, tau: float) -> None:
    s = load_system(name, overrides=[TABLE] if am == "table" else [])
    opts = SimulationOptions(duration_s=4.0, initial_pitch_deg=10.0, time_lag_s=tau, **FIXED)  # type: ignore[arg-type]
    planar, full = simulate(s, opts), simulate3d(s, opts)
    assert planar.rhs_evaluations == full.rhs_evaluations  # the same steps (none rejected)
    for key in PLANAR_KEYS:
        np.testing.assert_allclose(full[key], planar[key], rtol=0.0, atol=1e-9 * (1.0 + np.max(np.abs(planar[key]))),
                                   err_msg=key)
    tilt = np.abs(np.arctan2(np.sin(planar["theta"]), np.cos(planar["theta"])))  # tumbling runs pass pi
    np.testing.assert_allclose(full["theta"], tilt, atol=1e-9)
    np.testing.assert_allclose(full["alpha"], np.abs(planar["alpha"]), atol=1e-9)
    for key in ("north", "v", "p", "r", "p_dot", "r_dot"):
        assert np.max(np.abs(full[key])) < 1e-12, key  # the motion stays in its plane
    assert np.ptp(planar["q"]) > 1e-3  # the planar run really moves


@pytest.mark.parametrize("name", ["default", "cruciform_4to1", "prometheus_drogue"])
def test_right_hand_side_equals_the_planar_kernel_on_random_planar_states(name: str) -> None:
    s = load_system(name)
    p = ModelParams.from_system(s)
    k3 = kernel3d_data(s, wind_series(WindOptions(), duration_s=1.0, airspeed_mps=1.0))
    rng = np.random.default_rng(16)
    out, va = np.zeros(N_OUT3), np.zeros(3)
    for _ in range(200):
        th, u, q = rng.uniform(-1.0, 1.0), rng.uniform(-4.0, 4.0), rng.uniform(-1.0, 1.0)
        w, h = rng.uniform(3.0, 15.0), rng.uniform(100.0, 3000.0)
        uc, wc = rng.uniform(-4.0, 4.0), rng.uniform(3.0, 15.0)
        lag = bool(rng.integers(2))
        ref = fastpath.accelerations(pack(p), th, u, w, q, h, aero_velocity=(uc, wc) if lag else None)
        y = np.array([0.0, 0.0, h, math.cos(th / 2), 0.0, math.sin(th / 2), 0.0, u, 0.0, w, 0.0, q, 0.0, 0.0])
        va[:] = (uc, 0.0, wc)
        assert accel3(k3, 0.0, y, lag, va, 0.0, math.nan, out, np.zeros(N_WK)) == 0
        scale = 1.0 + abs(float(ref.u_dot)) + abs(float(ref.w_dot))
        for got, want in ((out[0], ref.u_dot), (out[2], ref.w_dot), (out[4], ref.q_dot)):
            assert got == pytest.approx(float(want), abs=1e-12 * scale)
        assert out[1] == 0.0 and out[3] == 0.0 and out[5] == 0.0
        assert out[6] == pytest.approx(abs(float(ref.alpha)), abs=1e-14)
        assert out[8] == pytest.approx(float(ref.k11), abs=1e-12)


def _free_rhs(k3: object, rho: float):  # type: ignore[no-untyped-def]
    out, va, dy, wk = np.zeros(N_OUT3), np.zeros(3), np.zeros(14), np.zeros(N_WK)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        assert accel3(k3, t, np.ascontiguousarray(y), False, va, 0.0, rho, out, wk) == 0
        derivatives(np.ascontiguousarray(y), out, dy, wk)
        return dy.copy()

    return rhs


@pytest.mark.parametrize("name", ["default", "cruciform_4to1", "prometheus_main"])
def test_kinetic_energy_is_conserved_without_aerodynamics_and_gravity(name: str) -> None:
    s = load_system(name, overrides=["apparent_mass={model: constant, k11: 1.3, k33: 2.0, k55: 0.4}"])
    d = s.derived(altitude_m=1000.0)
    k3 = kernel3d_data(s, wind_series(WindOptions(), duration_s=1.0, airspeed_mps=1.0), gravity=False, aero=False)
    y0 = np.array([0.0, 0.0, 1000.0, 0.9, 0.1, -0.3, 0.2, 1.5, -2.0, 7.0, 0.4, -0.3, 6.0, 0.0])
    y0[3:7] /= np.linalg.norm(y0[3:7])
    sol = solve_ivp(_free_rhs(k3, d.rho), (0.0, 10.0), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    mm = mass_matrix3d(d, izz=s.izz)
    nu = sol.y[7:13]
    ke = 0.5 * np.einsum("in,ij,jn->n", nu, mm, nu)
    assert np.ptp(nu[4]) > 0.1  # the gyroscopic terms really exchange energy between the rates
    assert np.ptp(ke) / ke[0] < 1e-9
    assert np.max(np.abs(np.linalg.norm(sol.y[3:7], axis=0) - 1.0)) < 1e-9


def _physical(r: dict[str, np.ndarray], system_origin: float) -> dict[str, np.ndarray]:
    """Canopy mouth-centre position in ENU from the columns of a run with origin ``system_origin``."""
    x, y, z, w = (r[f"orientation_{k}"] for k in ("x", "y", "z", "w"))
    up_e, up_n, up_u = 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)
    # the mouth centre is origin_m above O along the store's upward axis
    return {"e": r["x_e"] + system_origin * up_e, "n": r["north"] + system_origin * up_n,
            "u": r["altitude"] + system_origin * up_u}


def test_moving_the_origin_leaves_the_3d_motion_unchanged() -> None:
    base = load_system("default", overrides=["time_lag.tau_s=0.2"])
    o3 = Options3D(spin_rate_dps=120.0, coning_deg=8.0, wind=WindOptions(speed_mps=4.0, direction_deg=30.0,
                                                                          turbulence_mps=0.5))
    opts = SimulationOptions(duration_s=6.0, initial_pitch_deg=10.0, **FIXED)  # type: ignore[arg-type]
    runs = {}
    for origin in (0.0, 4.0):
        s = base.with_origin(origin)
        # the same physical release: O moved along the axis, its velocity by omega x r
        d = s.derived(altitude_m=1000.0)
        y = initial_state3d(opts, o3, base.derived(altitude_m=1000.0).V0, wind_series(o3.wind, duration_s=6.0,
                                                                                      airspeed_mps=d.V0).steady)
        dz = origin  # O' is origin_m below the mouth centre: r_O' = r_O + C (0, 0, dz)
        c2 = np.array([2 * (y[4] * y[6] + y[3] * y[5]), 2 * (y[5] * y[6] - y[3] * y[4]),
                       1 - 2 * (y[4] ** 2 + y[5] ** 2)])
        y[0], y[1], y[2] = y[0] + dz * c2[0], y[1] + dz * c2[1], y[2] - dz * c2[2]
        p, q = y[10], y[11]
        y[7], y[8] = y[7] + q * dz, y[8] - p * dz
        runs[origin] = (simulate3d(s, opts, Options3D(wind=o3.wind, initial_state=tuple(y))), origin)
    a, b = (_physical(r.columns, o) for r, o in runs.values())
    for key in a:
        np.testing.assert_allclose(a[key], b[key], atol=1e-9 * 1000.0, rtol=0, err_msg=key)
    ra, rb = runs[0.0][0], runs[4.0][0]
    for key in ("theta", "alpha", "p", "q", "r", "delta", "k11", "orientation_w", "orientation_z"):
        np.testing.assert_allclose(ra[key], rb[key], atol=1e-9, err_msg=key)


def test_rotating_the_problem_about_the_vertical_rotates_the_track() -> None:
    s = load_system("cruciform_4to1", overrides=["time_lag.tau_s=0.3"])
    opts = SimulationOptions(duration_s=6.0, initial_pitch_deg=12.0, **FIXED)  # type: ignore[arg-type]
    psi = math.radians(57.0)
    runs = []
    for turn in (0.0, psi):
        wind = WindOptions(speed_mps=5.0, direction_deg=20.0 + math.degrees(turn))
        y = initial_state3d(opts, Options3D(spin_rate_dps=90.0, coning_deg=6.0), s.derived(altitude_m=1000.0).V0,
                            wind_series(WindOptions(speed_mps=5.0, direction_deg=20.0), duration_s=1.0,
                                        airspeed_mps=1.0).steady)
        qz = np.array([math.cos(turn / 2), 0.0, 0.0, math.sin(turn / 2)])  # about E z (down)
        q = y[3:7]
        y[3:7] = [qz[0] * q[0] - qz[3] * q[3], qz[0] * q[1] - qz[3] * q[2], qz[0] * q[2] + qz[3] * q[1],
                  qz[0] * q[3] + qz[3] * q[0]]
        runs.append(simulate3d(s, opts, Options3D(wind=wind, initial_state=tuple(y))))
    a, b = runs
    for key in ("theta", "alpha", "u", "v", "w", "p", "q", "r", "altitude", "delta", "airspeed"):
        np.testing.assert_allclose(b[key], a[key], atol=1e-9, err_msg=key)
    # E is (east, south, down): a turn by psi about down is clockwise seen from above
    east = a["x_e"] * math.cos(psi) + a["north"] * math.sin(psi)
    north = -a["x_e"] * math.sin(psi) + a["north"] * math.cos(psi)
    np.testing.assert_allclose(b["x_e"], east, atol=1e-9)
    np.testing.assert_allclose(b["north"], north, atol=1e-9)
    assert np.ptp(a["north"]) > 1.0


def test_a_steady_wind_carries_the_air_relative_motion_along() -> None:
    s = load_system("default", overrides=["time_lag.tau_s=0.3"])
    opts = SimulationOptions(duration_s=6.0, initial_pitch_deg=10.0, **FIXED)  # type: ignore[arg-type]
    o3 = Options3D(spin_rate_dps=200.0, coning_deg=5.0)
    calm = simulate3d(s, opts, o3)
    windy = simulate3d(s, opts, Options3D(spin_rate_dps=200.0, coning_deg=5.0,
                                          wind=WindOptions(speed_mps=5.0, direction_deg=270.0)))
    for key in ("theta", "alpha", "p", "q", "r", "altitude", "delta", "k11", "airspeed"):
        np.testing.assert_allclose(windy[key], calm[key], atol=1e-9, err_msg=key)
    # from the west (270 deg): blows towards the east at 5 m/s
    np.testing.assert_allclose(windy["x_e"], calm["x_e"] + 5.0 * calm["t"], atol=1e-8)
    np.testing.assert_allclose(windy["wind_east"], 5.0, atol=1e-12)


def test_turbulence_is_seeded_with_the_requested_rms() -> None:
    a = wind_series(WindOptions(turbulence_mps=1.0, length_scale_m=20.0, seed=3), duration_s=4000.0, airspeed_mps=7.0)
    b = wind_series(WindOptions(turbulence_mps=1.0, length_scale_m=20.0, seed=3), duration_s=4000.0, airspeed_mps=7.0)
    np.testing.assert_array_equal(a.c, b.c)
    knots = a.c[:, 3, :]  # spline values at the breakpoints = the Gauss-Markov draws
    assert np.std(knots, axis=1) == pytest.approx([1.0, 1.0, 1.0], rel=0.1)
    lag = round((20.0 / 7.0) / float(a.x[1] - a.x[0]))  # one correlation time
    corr = float(np.mean(knots[0, :-lag] * knots[0, lag:]) / np.var(knots[0]))
    assert corr == pytest.approx(math.exp(-1.0), abs=0.08)


# ---- linear coning modes against the nonlinear simulation ----------------------------------

CONING_CASES = {  # preset: (duration s, initial tilt deg)
    "cruciform_2to1": (40.0, 2.0), "cruciform_4to1": (12.0, 2.0), "ringslot": (20.0, 2.0),
    "prometheus_drogue": (5.0, 2.0), "prometheus_main": (8.0, 2.0),
    "hemispherical": (8.0, 0.1), "flat_circular": (8.0, 0.1), "default": (8.0, 0.1),  # growing: start small
}


def _ordered(z: np.ndarray) -> np.ndarray:
    return np.asarray(sorted(z, key=lambda x: (round(x.imag, 6), x.real)))


def coning_check(name: str, spin_dps: float, *, overrides: tuple[str, ...] = (),
                 duration_s: float | None = None) -> list[tuple[complex, complex]]:
    """(predicted, fitted) exponents of the two whirl modes of a small coning motion."""
    s = load_system(name, overrides=list(overrides))
    duration, tilt = CONING_CASES[name]
    duration = duration_s or duration
    pred, fit = simulated_coning(s, spin_dps=spin_dps, duration_s=duration, tilt_deg=tilt)
    if spin_dps == 0.0:  # the roots are the planar cubic's (core/stability/margins.py), in both planes
        every = coning_roots(s, spin_rad_s=0.0, altitude_m=900.0)
        np.testing.assert_allclose(_ordered(every), _ordered(analyze(s, altitude_m=900.0).eigenvalues), rtol=1e-9)
    return [(complex(a), complex(b)) for a, b in zip(pred, fit, strict=True)]


@pytest.mark.parametrize("spin_dps", [0.0, 360.0])
@pytest.mark.parametrize("name", sorted(CONING_CASES))
def test_small_coning_motion_follows_the_linearised_3d_model(name: str, spin_dps: float) -> None:
    pairs = coning_check(name, spin_dps)
    assert len(pairs) == 2  # forward and backward whirl
    for lam, got in pairs:
        assert -got.real == pytest.approx(-lam.real, rel=0.03)
        assert got.imag == pytest.approx(lam.imag, rel=0.03)


def test_spin_splits_the_whirl_frequencies_as_the_gyroscopic_term_predicts() -> None:
    # a store with a large roll inertia, so that the split is well above the 3 % tolerance
    pairs = coning_check("cruciform_4to1", 360.0, overrides=("store.roll_inertia_kg_m2=400",))
    (l1, f1), (l2, f2) = sorted(pairs, key=lambda pr: pr[0].imag)
    split_pred, split_fit = abs(l2.imag) - abs(l1.imag), abs(f2.imag) - abs(f1.imag)
    assert abs(split_pred) > 0.3 * abs(l2.imag)
    assert split_fit == pytest.approx(split_pred, rel=0.03)
    for lam, got in pairs:
        assert -got.real == pytest.approx(-lam.real, rel=0.03)
        assert got.imag == pytest.approx(lam.imag, rel=0.03)


@pytest.mark.parametrize(("name", "duration_s"), [("cruciform_4to1", 30.0), ("ringslot", 20.0)])
def test_spinning_coning_with_the_time_lag_follows_the_pade_linearisation(name: str, duration_s: float) -> None:
    pairs = coning_check(name, 360.0, overrides=("time_lag.tau_s=0.3",), duration_s=duration_s)
    free = coning_roots(load_system(name), spin_rad_s=-2.0 * math.pi, altitude_m=900.0)
    assert len(pairs) == 2
    for lam, got in pairs:
        assert -got.real == pytest.approx(-lam.real, rel=0.03)
        assert got.imag == pytest.approx(lam.imag, rel=0.03)
        # the lag really moved the root (the check is not the lag-free one in disguise)
        assert np.min(np.abs(free - lam)) > 0.1
