"""The compiled UKF gives the estimates of the filterpy reference (the test oracle).

Same seeded synthetic drop (variable apparent mass in the truth, consumer sensors) through
both; every estimate field and NIS agrees to 1e-6. The compiled process and
measurement models also agree with the numpy ones state by state, for the model options the
drop does not exercise (variable apparent-mass tables, Pade lag, orientation, every sensor).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation import kernel
from parachute_ros.core.estimation.compiled import CompiledUKF
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.jit import AVAILABLE
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import ImuSample

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba not installed")
CFG = EstimatorConfig.defaults()


def _run(drop: Any, backend: str, cfg: EstimatorConfig = CFG) -> tuple[list[Any], DescentEstimator]:
    est = DescentEstimator(drop.filter_system, cfg, backend=backend)
    out = [est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
           for s in drop.samples]
    return out, est


def _worst(a: list[Any], b: list[Any]) -> float:
    assert len(a) == len(b)
    worst = 0.0
    for ea, eb in zip(a, b, strict=True):
        assert (ea is None) == (eb is None)
        if ea is None or eb is None:
            continue
        ra, rb = ea.row(), eb.row()
        assert ra.keys() == rb.keys() and ea.nis.keys() == eb.nis.keys()
        worst = max([worst, *(abs(ra[k] - rb[k]) for k in ra),
                     *(abs(ea.nis[k] - eb.nis[k]) for k in ea.nis)])
    return worst


def test_compiled_equals_the_filterpy_reference_on_a_seeded_drop() -> None:
    drop = make_drop("hemispherical", duration_s=1.5, seed=11)
    runs = {b: _run(drop, b) for b in ("compiled", "reference")}
    assert isinstance(runs["compiled"][1].backend, CompiledUKF)
    n_est = sum(e is not None for e in runs["compiled"][0])
    assert n_est > 100 and runs["compiled"][1].health()["resets"] == 0
    assert _worst(runs["compiled"][0], runs["reference"][0]) < 1e-6
    assert np.allclose(runs["compiled"][1].x, runs["reference"][1].x, rtol=1e-9, atol=1e-6)
    assert np.allclose(runs["compiled"][1].P, runs["reference"][1].P, rtol=1e-6, atol=1e-9)


def test_compiled_equals_the_reference_with_the_variable_apparent_mass_tables() -> None:
    drop = make_drop("hemispherical", duration_s=1.0, seed=5)
    cfg = CFG.with_updates({"model.apparent_mass": "system"})
    sys_var = load_system("hemispherical", overrides={
        "apparent_mass": {"model": "table", "table": "illustrative_hemispherical"}})
    drop.filter_system = sys_var
    a, _ = _run(drop, "compiled", cfg)
    b, _ = _run(drop, "reference", cfg)
    assert sum(e is not None for e in a) > 50
    assert _worst(a, b) < 1e-6


def test_heun_prediction_equals_across_backends_and_stays_within_rk4_truncation() -> None:
    """model.integrator = heun: compiled == filterpy reference; against RK4 at 400 Hz the
    estimates move by far less than their errors (2nd against 4th order at h = 2.5 ms)."""
    drop = make_drop("hemispherical", duration_s=2.0, seed=11, imu_rate_hz=400.0)
    heun = CFG.with_updates({"model.integrator": "heun"})
    comp, _ = _run(drop, "compiled", heun)
    ref, _ = _run(drop, "reference", heun)
    rk4, _ = _run(drop, "compiled")
    assert _worst(comp, ref) < 1e-6
    pairs = [(a, b) for a, b in zip(comp, rk4, strict=True) if a is not None and b is not None]
    assert len(pairs) > 700
    assert 0.0 < max(abs(a.theta - b.theta) for a, b in pairs) < np.radians(0.01)
    assert max(abs(a.descent_rate - b.descent_rate) for a, b in pairs) < 1e-3
    assert max(abs(a.theta_std - b.theta_std) for a, b in pairs) < np.radians(0.01)


@pytest.mark.parametrize("options", [
    {}, {"model.apparent_mass": "system"}, {"model.time_lag": "pade"}, {"model.integrator": "heun"},
    {"model.disturbance_states": False, "model.estimate_apparent_mass": False,
     "model.estimate_drag_scale": False}])
def test_compiled_process_and_measurement_models_equal_the_numpy_ones(options: dict[str, Any]
                                                                      ) -> None:
    system = load_system("hemispherical", overrides={
        "time_lag": {"tau_s": 0.2}, "apparent_mass": {"model": "table",
                                             "table": "illustrative_hemispherical"}})
    est = DescentEstimator(system, CFG.with_updates(options))
    lo = est.layout
    rng = np.random.default_rng(3)
    xs = np.zeros((40, lo.n))
    xs[:, lo.altitude] = rng.uniform(200.0, 3000.0, 40)
    xs[:, lo.theta] = rng.uniform(-0.6, 0.6, 40)
    xs[:, lo.u] = rng.uniform(-3.0, 3.0, 40)
    xs[:, lo.w] = rng.uniform(15.0, 40.0, 40)
    xs[:, lo.q] = rng.uniform(-1.0, 1.0, 40)
    xs[:, 5:] = rng.normal(0.0, 0.05, (40, lo.n - 5))
    if lo.has("lag_uc"):
        xs[:, lo.index("lag_uc")] = xs[:, lo.u] + 0.3
        xs[:, lo.index("lag_w")] = xs[:, lo.w] - 0.5
    backend = CompiledUKF(lo.n, est.process, est.model, alpha=1.0, beta=2.0, kappa=0.0)
    for dt in (0.0025, 0.013):
        np.testing.assert_allclose(backend.propagate(xs, dt), est.process.propagate(xs, dt),
                                   rtol=1e-12, atol=1e-10)
    meas = [Measurement("accel", np.zeros(2), np.eye(2)), Measurement("gyro", np.zeros(1), np.eye(1)),
            Measurement("baro", np.zeros(1), np.eye(1)),
            Measurement("orientation", np.zeros(1), np.eye(1), theta_measured=3.0)]
    scratch = kernel.scratch_for(backend.data)
    for m in meas:
        expected = est._hx(xs, m)
        got, status = kernel.measure_many(*backend.data.args(), kernel.SENSOR_CODES[m.sensor],
                                          xs, m.theta_measured, scratch)
        assert status == kernel.OK
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9, err_msg=m.sensor)
