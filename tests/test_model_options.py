"""Apparent-mass loop, time lag and configuration errors of the model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.dynamics import ModelParams, _delta, accelerations
from parachute_ros.core.model.system import load_system
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate


# ---- variable apparent mass: the delta loop -----------------------------------------------
def test_delta_loop_converges_to_a_self_consistent_fixed_point() -> None:
    s = load_system("default")
    p = ModelParams.from_system(s)
    theta = np.array([0.25, -0.1, 0.4])
    u, w, q = np.array([-2.0, 1.0, -3.0]), np.array([6.0, 9.0, 5.0]), np.array([0.3, -0.2, 0.5])
    acc = accelerations(p, theta, u, w, q, 1000.0)
    implied = _delta(p, u, w, q, acc.u_dot, acc.w_dot, acc.q_dot)
    assert np.max(np.abs(implied - acc.delta)) < 1e-8
    assert acc.iterations > 1
    _, k33_ref, _ = s.apparent_mass.reference_coefficients()
    # the coefficients really vary with delta: not the steady-descent values
    assert np.min(np.abs(acc.k33 - k33_ref)) > 0.05
    # evaluating k at the converged delta reproduces the returned coefficients
    k11, k33 = s.apparent_mass.coefficients(acc.delta, acc.alpha)
    assert np.allclose(k11, acc.k11) and np.allclose(k33, acc.k33)


def test_variable_apparent_mass_changes_the_motion_but_not_the_terminal_speed() -> None:
    base = dict(duration_s=20.0, altitude_m=1500.0, initial_pitch_deg=10.0, ground_altitude_m=None)
    var = simulate(load_system("cruciform_4to1", overrides={
        "apparent_mass": {"model": "table", "table": "illustrative_hemispherical"}}),
        SimulationOptions(**base))
    const = simulate(load_system("cruciform_4to1"), SimulationOptions(**base))
    assert np.max(np.abs(var["theta"] - const["theta"])) > math.radians(0.3)
    assert float(var["descent_rate"][-1]) == pytest.approx(float(const["descent_rate"][-1]), rel=2e-3)
    assert np.ptp(var["k33"]) > 0.2 and np.ptp(const["k33"]) == 0.0


# ---- time lag --------------------------------------------------------------------------------
def test_zero_lag_reproduces_the_lag_free_model_exactly_and_small_lag_is_close() -> None:
    s = load_system("hemispherical")
    base = dict(duration_s=15.0, altitude_m=1000.0, initial_pitch_deg=10.0)
    free = simulate(s, SimulationOptions(**base))
    zero = simulate(s, SimulationOptions(**base, time_lag_s=0.0))
    for col in ("theta", "alpha", "u", "w", "q", "altitude"):
        assert np.array_equal(free[col], zero[col])
    tiny = simulate(s, SimulationOptions(**base, time_lag_s=1e-3))
    assert np.max(np.abs(tiny["theta"] - free["theta"])) < math.radians(0.2)


def test_time_lag_changes_the_pitching_motion() -> None:
    s = load_system("hemispherical")
    base = dict(duration_s=20.0, altitude_m=1000.0, initial_pitch_deg=10.0)
    free = simulate(s, SimulationOptions(**base))
    lag = simulate(s, SimulationOptions(**base, time_lag_s=0.3))
    assert np.max(np.abs(lag["theta"] - free["theta"])) > math.radians(1.0)


# ---- configuration errors -----------------------------------------------------------------
def _expect(overrides: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_system("hemispherical", overrides=overrides)


def test_unknown_key_is_named() -> None:
    _expect({"store.mas_kg": 60}, r"store: unknown key 'mas_kg'")
    _expect({"canopy.diamter_m": 6}, r"canopy: unknown key 'diamter_m'")


def test_negative_mass_is_refused_with_field_and_value() -> None:
    _expect({"store.mass_kg": -3.0}, r"store\.mass_kg: must be > 0, got -3\.0")
    _expect({"canopy.mass_kg": -1}, r"canopy\.mass_kg: must be >= 0, got -1")


def test_nan_is_refused() -> None:
    _expect({"store.mass_kg": float("nan")}, r"store\.mass_kg: must be finite, got nan")
    _expect({"canopy.aero.CN": [0, float("nan"), 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]},
            r"canopy\.aero\.CN\.y: values must be finite")


def test_non_monotonic_alpha_table_is_refused() -> None:
    alpha = [0, 4, 8, 6, 16, 20, 25, 30, 40, 50, 60, 75, 90]
    _expect({"canopy.aero.alpha_deg": alpha},
            r"canopy\.aero\.alpha_deg: breakpoints must be strictly increasing, got 8\.0 then 6\.0")


def test_wrong_types_and_missing_fields() -> None:
    _expect({"store.mass_kg": "heavy"}, r"store\.mass_kg: must be a number, got 'heavy'")
    _expect({"apparent_mass.model": "magic"}, r"apparent_mass\.model: must be one of")
    _expect({"lines.length_m": 2.0}, r"lines\.length_m: 2\.0 m must exceed the mouth radius 3 m")
    with pytest.raises(ConfigError, match=r"store\.mass_kg: required field is missing"):
        load_system({"canopy": {"preset": "hemispherical", "diameter_m": 6.0, "mass_kg": 1.0},
                     "lines": {"length_m": 6.0}, "store": {}})


def test_user_csv_aero_table_loads(tmp_path: Path) -> None:
    csv = tmp_path / "aero.csv"
    csv.write_text("# measured in a wind tunnel\nalpha_deg,CN,CT\n0,0,0.8\n10,0.1,0.78\n30,0.25,0.7\n90,0.1,0.5\n")
    s = load_system("hemispherical", overrides={"canopy.aero": {"file": str(csv)}})
    assert float(s.canopy.ct(0.0)) == pytest.approx(0.8)
    assert float(s.canopy.cn(math.radians(-10))) == pytest.approx(-0.1)
    bad = tmp_path / "bad.csv"
    bad.write_text("alpha,CN,CT\n0,0,0.8\n")
    with pytest.raises(ConfigError, match=r"missing column 'alpha_deg'"):
        load_system("hemispherical", overrides={"canopy.aero": {"file": str(bad)}})


def test_unknown_preset_lists_the_available_ones() -> None:
    expected = r"no file 'parafoil' and no preset of that name; presets: \[.*'hemispherical'"
    with pytest.raises(ConfigError, match=expected):
        load_system("parafoil")
