"""The compiled fast path computes the same model as the NumPy path.

* the bicubic k tables equal FITPACK's interpolating RectBivariateSpline and are C1;
* the scalar kernel (delta loop included) equals dynamics.accelerations to 1e-10 on random
  states, with and without time lag, store drag and a given density, and raises the same errors;
* the compiled DOP853 run equals the SciPy-driven run within the integration tolerance;
* without numba everything falls back to the NumPy path.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RectBivariateSpline

from parachute_ros.core import jit
from parachute_ros.core.errors import ConfigError, ConvergenceError, SolverError
from parachute_ros.core.model import fastpath
from parachute_ros.core.model.dynamics import ModelParams, accelerations
from parachute_ros.core.model.system import load_system
from parachute_ros.core.model.tables import GridTable2D
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

needs_numba = pytest.mark.skipif(not jit.AVAILABLE, reason="numba (the 'fast' extra) not installed")
REPO = Path(__file__).resolve().parents[1]


# ---- tables --------------------------------------------------------------------------------
@pytest.mark.parametrize("nx, ny", [(8, 6), (4, 5), (3, 4), (2, 5), (2, 2)])
def test_bicubic_table_is_the_interpolating_spline_of_fitpack(nx: int, ny: int) -> None:
    rng = np.random.default_rng(nx * 10 + ny)
    x = np.cumsum(rng.uniform(0.1, 1.0, nx))
    y = np.cumsum(rng.uniform(0.1, 1.0, ny))
    z = rng.normal(size=(nx, ny))
    table = GridTable2D(x, y, z)
    ref = RectBivariateSpline(x, y, z, kx=min(3, nx - 1), ky=min(3, ny - 1), s=0)
    xq = rng.uniform(x[0], x[-1], 500)
    yq = rng.uniform(y[0], y[-1], 500)
    assert np.max(np.abs(table(xq, yq) - ref.ev(xq, yq))) < 1e-10
    assert np.allclose(table(x[:, None], y[None, :]), z, atol=1e-12)  # interpolates the nodes
    # clamped outside the grid
    assert float(table(x[0] - 5.0, y[-1] + 5.0)) == pytest.approx(z[0, -1], abs=1e-12)


def test_bicubic_table_is_smooth_across_cell_boundaries() -> None:
    t = load_system("default").apparent_mass.k33_table
    eps = 1e-7
    for xb in t.x[1:-1]:
        for yq in (0.05, 0.3, 1.0):
            left = (t(xb - eps, yq) - t(xb - 2 * eps, yq)) / eps
            right = (t(xb + 2 * eps, yq) - t(xb + eps, yq)) / eps
            assert abs(float(t(xb - eps, yq) - t(xb + eps, yq))) < 1e-5  # continuous
            assert abs(float(left - right)) < 1e-3 * (1 + abs(float(left)))  # C1


# ---- kernel vs NumPy -------------------------------------------------------------------------
def _random_states(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "theta": rng.uniform(-0.8, 0.8, n), "u": rng.uniform(-5.0, 5.0, n),
        "w": rng.uniform(2.0, 14.0, n), "q": rng.uniform(-1.5, 1.5, n),
        "h": rng.uniform(-500.0, 9000.0, n), "uc": rng.uniform(-5.0, 5.0, n),
        "wc": rng.uniform(2.0, 14.0, n), "guess": rng.uniform(-0.4, 0.4, n),
        "rho": rng.uniform(0.4, 1.3, n),
    }


@pytest.mark.parametrize("name, overrides", [
    ("default", {}),
    ("default", {"store.drag_area_m2": 0.4, "apparent_mass.k55": 0.3}),
    ("hemispherical", {"store.drag_area_m2": 0.4}),
    ("cruciform_4to1", {"apparent_mass.model": "table", "apparent_mass.table": "illustrative_hemispherical",
                        "apparent_mass.preset": None}),
    ("ringslot", {"apparent_mass.preset": "potential_flow"}),
])
@pytest.mark.parametrize("lag", [False, True])
@pytest.mark.parametrize("given_rho", [False, True])
def test_kernel_equals_numpy_accelerations_on_random_states(
        name: str, overrides: dict[str, object], lag: bool, given_rho: bool) -> None:
    p = ModelParams.from_system(load_system(name, overrides=overrides))
    s = _random_states(400, seed=len(name) + 2 * lag + given_rho)
    kw = dict(aero_velocity=(s["uc"], s["wc"]) if lag else None, delta_guess=s["guess"],
              rho=s["rho"] if given_rho else None)
    ref = accelerations(p, s["theta"], s["u"], s["w"], s["q"], s["h"], **kw)  # type: ignore[arg-type]
    fast = fastpath.accelerations(p, s["theta"], s["u"], s["w"], s["q"], s["h"], **kw)  # type: ignore[arg-type]
    for field in ("u_dot", "w_dot", "q_dot", "alpha", "delta", "k11", "k33"):
        a, b = getattr(ref, field), getattr(fast, field)
        assert a.shape == b.shape
        assert np.max(np.abs(a - b) / (1.0 + np.abs(a))) < 1e-10, field
    assert fast.iterations == ref.iterations
    if p.am.variable:
        assert ref.iterations > 2  # the loop really iterated


def test_kernel_equals_numpy_in_the_brent_fallback() -> None:
    # max_iterations = 1 sends every state that is not converged after one fixed-point step
    # to the bracketing fallback, in both paths
    p = ModelParams.from_system(load_system("default", overrides={"apparent_mass.max_iterations": 1}))
    s = _random_states(200, seed=7)
    ref = accelerations(p, s["theta"], s["u"], s["w"], s["q"], s["h"])
    fast = fastpath.accelerations(p, s["theta"], s["u"], s["w"], s["q"], s["h"])
    assert np.max(np.abs(ref.delta - fast.delta)) < 1e-10
    assert np.max(np.abs(ref.q_dot - fast.q_dot)) < 1e-9
    one = fastpath.accelerations(p, 0.2, 1.0, 7.0, 0.3, 1000.0)  # scalar call, fallback too
    assert float(one.delta) == pytest.approx(float(accelerations(p, 0.2, 1.0, 7.0, 0.3, 1000.0).delta),
                                             abs=1e-12)


def test_kernel_raises_the_same_errors() -> None:
    p = ModelParams.from_system(load_system("default"))
    for fn in (accelerations, fastpath.accelerations):
        with pytest.raises(ConfigError, match="outside the standard-atmosphere range"):
            fn(p, 0.0, 0.0, 7.0, 0.0, 40000.0)
        with pytest.raises(ConvergenceError, match="apparent-mass loop did not converge at u=nan"):
            fn(p, 0.0, float("nan"), 7.0, 0.0, 1000.0)


# ---- compiled simulation vs SciPy-driven simulation ----------------------------------------
@needs_numba
@pytest.mark.parametrize("name, tau, duration", [
    ("hemispherical", 0.0, 12.0), ("hemispherical", 0.3, 12.0), ("cruciform_4to1", 0.3, 12.0),
    ("default", 0.3, 5.0),
])
def test_compiled_run_equals_scipy_run_within_tolerance(name: str, tau: float, duration: float) -> None:
    s = load_system(name)
    base = dict(duration_s=duration, altitude_m=1000.0, initial_pitch_deg=10.0, time_lag_s=tau)
    fast = simulate(s, SimulationOptions(**base, engine="compiled"))  # type: ignore[arg-type]
    ref = simulate(s, SimulationOptions(**base, engine="numpy"))  # type: ignore[arg-type]
    assert fast.engine == "compiled" and ref.engine == "numpy"
    assert np.array_equal(fast.t, ref.t)
    assert np.max(np.abs(fast["theta"] - ref["theta"])) < 2e-5  # rad
    assert np.max(np.abs(fast["w"] - ref["w"])) < 1e-4  # m/s
    assert np.max(np.abs(fast["altitude"] - ref["altitude"])) < 1e-4  # m
    assert np.max(np.abs(fast["k33"] - ref["k33"])) < 1e-3
    # same algorithm and step control: the step sequences differ only through rounding (which
    # flips a few accept/reject decisions), not by the factors another method would give
    assert abs(fast.rhs_evaluations - ref.rhs_evaluations) < 0.1 * ref.rhs_evaluations


@needs_numba
def test_compiled_run_stops_at_the_ground_like_the_scipy_run() -> None:
    s = load_system("cruciform_4to1")
    base = dict(duration_s=60.0, altitude_m=40.0, initial_pitch_deg=5.0)
    fast = simulate(s, SimulationOptions(**base, engine="compiled"))  # type: ignore[arg-type]
    ref = simulate(s, SimulationOptions(**base, engine="numpy"))  # type: ignore[arg-type]
    assert fast.hit_ground and ref.hit_ground
    assert float(fast.t[-1]) == pytest.approx(float(ref.t[-1]), abs=1e-6)
    assert abs(float(fast["altitude"][-1])) < 1e-6


@needs_numba
def test_zero_lag_is_the_lag_free_model_exactly_in_the_compiled_engine() -> None:
    s = load_system("default")
    base = dict(duration_s=8.0, engine="compiled")
    free = simulate(s, SimulationOptions(**base))  # type: ignore[arg-type]
    zero = simulate(s, SimulationOptions(**base, time_lag_s=0.0))  # type: ignore[arg-type]
    lag = simulate(s, SimulationOptions(**base, time_lag_s=0.3))  # type: ignore[arg-type]
    for col in ("theta", "u", "w", "q", "k11", "delta"):
        assert np.array_equal(free[col], zero[col])
    assert np.max(np.abs(lag["theta"] - free["theta"])) > math.radians(0.5)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_leaving_the_atmosphere_table_is_a_solver_error(engine: str) -> None:
    if engine == "compiled" and not jit.AVAILABLE:
        pytest.skip("numba not installed")
    opts = SimulationOptions(duration_s=30.0, altitude_m=-900.0, ground_altitude_m=None, engine=engine)
    with pytest.raises(SolverError, match=r"simulation of 'hemispherical' failed: .*altitude -10\d\d\.\d m "
                                          r"is outside the standard-atmosphere range"):
        simulate(load_system("hemispherical"), opts)


@needs_numba
def test_120_s_variable_apparent_mass_descent_with_lag_runs_compiled() -> None:
    """The compiled engine integrates a long variable-apparent-mass descent with the time lag (its
    speed, 0.40 s, is a benchmark figure: docs/performance.md; a wall-clock bound here flaked under load)."""
    s = load_system("default")
    opts = SimulationOptions(duration_s=120.0, altitude_m=1500.0, time_lag_s=0.1, engine="compiled")
    r = simulate(s, opts)
    assert not r.hit_ground and float(r.t[-1]) == pytest.approx(120.0)
    assert np.ptp(r["k33"]) > 0.2  # the apparent mass really varied


# ---- without numba ---------------------------------------------------------------------------
def _run_python(code: str, env_extra: dict[str, str] | None = None) -> str:
    env = dict(os.environ, **(env_extra or {}))
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    return out.stdout.strip()


@pytest.mark.slow
def test_without_numba_the_numpy_engine_is_used() -> None:
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "from parachute_ros.core import jit\n"
        "from parachute_ros.core.simulation.simulate import SimulationOptions, simulate\n"
        "from parachute_ros.core.model.system import load_system\n"
        "from parachute_ros.core.errors import ConfigError\n"
        "r = simulate(load_system('hemispherical'), SimulationOptions(duration_s=2.0))\n"
        "try:\n"
        "    SimulationOptions(engine='compiled').validate()\n"
        "    msg = 'accepted'\n"
        "except ConfigError as err:\n"
        "    msg = str(err)\n"
        "print(jit.AVAILABLE, r.engine, round(float(r['theta'][-1]), 6), msg, sep='|')\n"
    )
    available, engine, theta, msg = _run_python(code).split("|")
    assert (available, engine) == ("False", "numpy")
    assert "'compiled' needs numba" in msg
    ref = simulate(load_system("hemispherical"), SimulationOptions(duration_s=2.0, engine="numpy"))
    assert float(theta) == pytest.approx(float(ref["theta"][-1]), abs=2e-6)
    env_off = _run_python("from parachute_ros.core import jit; print(jit.AVAILABLE)",
                          {"PARACHUTE_ROS_NUMBA": "0"})
    assert env_off == "False"


# ---- stop events and the stall guard, both engines ------------------------------------------
@needs_numba
def test_stop_beyond_tables_ends_both_engines_where_alpha_reaches_the_table_end() -> None:
    s = load_system("hemispherical")
    base = dict(duration_s=40.0, time_lag_s=0.3, stop_beyond_tables=True)
    runs = [simulate(s, SimulationOptions(**base, engine=e)) for e in ("compiled", "numpy")]  # type: ignore[arg-type]
    for r in runs:
        assert r.tumbled and not r.hit_ground
        assert abs(float(r["alpha"][-1])) == pytest.approx(math.pi / 2, abs=1e-6)
        assert np.all(np.abs(r["alpha"][:-1]) < math.pi / 2)
        assert any("the system tumbled" in n for n in r.notes)
    assert float(runs[0].t[-1]) == pytest.approx(float(runs[1].t[-1]), abs=1e-4)
    assert 10.0 < float(runs[0].t[-1]) < 40.0
    # without the option the same run continues beyond the tables and says so
    free = simulate(s, SimulationOptions(duration_s=24.0, time_lag_s=0.3, engine="compiled"))
    assert not free.tumbled and any(n.startswith("angle of attack left the aerodynamic tables")
                                    for n in free.notes)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_a_run_that_needs_too_many_evaluations_is_a_solver_error(engine: str) -> None:
    if engine == "compiled" and not jit.AVAILABLE:
        pytest.skip("numba not installed")
    opts = SimulationOptions(duration_s=60.0, max_rhs_evaluations=1500, engine=engine)
    with pytest.raises(SolverError, match=r"integration stalled at t = \d+\.\d+ s \(theta = .* more "
                                          r"than 1500 right-hand-side evaluations"):
        simulate(load_system("hemispherical"), opts)


def test_cache_entries_of_changed_sources_are_dropped_together(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # numba keys a cache entry on its own file only; an edit of model/kernel.py must also drop the
    # entries of simulation/dop853.py (another cache folder), which contain the old kernel code
    folders = {g.anchor.parent.name: tmp_path / g.anchor.parent.name for g in jit.CACHE_GROUPS}
    for d in folders.values():
        d.mkdir()
        (d / "parachute_ros_jit.sha256").write_text("fingerprint of older sources")
    monkeypatch.setattr(jit, "_cache_dirs", lambda group: [folders[group.anchor.parent.name]])
    ours = [folders["model"] / "kernel.bicubic-71.py311.nbi",
            folders["simulation"] / "dop853.integrate-150.py311.1.nbc"]
    other = folders["model"] / "othermodule.f-3.py311.nbi"
    for f in (*ours, other):
        f.write_text("x")
    jit._drop_stale_cache()
    assert not any(f.exists() for f in ours) and other.exists()
    fingerprints = {(d / "parachute_ros_jit.sha256").read_text() for d in folders.values()}
    assert {len(f) for f in fingerprints} == {64} and len(fingerprints) == 2
    ours[0].write_text("x")  # an entry compiled from the current sources stays
    jit._drop_stale_cache()
    assert ours[0].exists()
