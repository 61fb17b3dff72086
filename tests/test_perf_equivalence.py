"""The compiled UKF gives the estimates of the filterpy reference (the test oracle).

Same seeded synthetic drop (variable apparent mass in the truth, consumer sensors) through
both; every estimate field and NIS agrees to 1e-6. The compiled process and
measurement models also agree state by state with a NumPy oracle written here on the model's
own functions (``core.model.dynamics``, ``core.model.kinematics``, ``core.model.atmosphere``),
for the model options the drop does not exercise (variable apparent-mass tables, Pade lag,
orientation, every sensor).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, cast

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation.compiled import CompiledUKF
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.jit import AVAILABLE
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import ConstantApparentMass
from parachute_ros.core.model.dynamics import ModelParams, accelerations, kinematics
from parachute_ros.core.model.kinematics import specific_force_body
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


class NumpyModel:
    """The filter's process and measurement models (docs/model.md §2, §6, §9) in NumPy, for
    states (..., n): the oracle of the compiled kernel."""

    def __init__(self, est: DescentEstimator, system: Any) -> None:
        self.lo: StateLayout = est.layout
        self.p = ModelParams.from_system(est.system)
        self.point = est.imu_point
        self.tau = system.time_lag_s if est.cfg.model.time_lag == "pade" else 0.0
        self.tau_d, self.heun, self.max_step = 0.05, est.cfg.model.integrator == "heun", est.cfg.model.max_step_s
        self.tau_wind = est.cfg.wind.tau_s

    def _opt(self, name: str) -> int | None:
        return self.lo.optional(name)

    def body_accelerations(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        th, u, w, q = x[..., 1], x[..., 2], x[..., 3], x[..., 4]
        params, am = self.p, self.p.am
        if (i_k := self._opt("log_k11")) is not None and isinstance(am, ConstantApparentMass):
            k11 = am.k11 * np.exp(np.clip(x[..., i_k], -5.0, 5.0))
            k33 = am.k33 * np.exp(np.clip(x[..., i_k + 1], -5.0, 5.0))
            params = replace(params, am=replace(am, k11=cast(float, k11), k33=cast(float, k33)))
        aero = None
        i_lag, i_s = self._opt("lag_uc"), self._opt("log_drag_scale")
        if i_lag is not None or i_s is not None:
            uc, wc = u + q * self.p.z_c, w
            if (i_r := self._opt("lag_uc_rate")) is not None:  # second-order Pade: v - tau rate
                uc, wc = uc - self.tau * x[..., i_r], wc - self.tau * x[..., i_r + 1]
            elif i_lag is not None:
                uc, wc = 2.0 * x[..., i_lag] - uc, 2.0 * x[..., i_lag + 1] - wc
            if i_s is not None:
                root = np.exp(0.5 * np.clip(x[..., i_s], -10.0, 10.0))
                uc, wc = root * uc, root * wc
            aero = (uc, wc)
        rho = atmosphere.density_clamped(x[..., 0] - self.p.z_c * np.cos(th))
        acc = accelerations(params, th, u, w, q, x[..., 0], rho=rho, aero_velocity=aero)
        if (i_d := self._opt("dist_u")) is None:
            return acc.u_dot, acc.w_dot, acc.q_dot
        return acc.u_dot + x[..., i_d], acc.w_dot + x[..., i_d + 1], acc.q_dot + x[..., i_d + 2]

    def derivative(self, x: np.ndarray) -> np.ndarray:
        d = np.zeros_like(x)
        d[..., 0] = kinematics(x[..., 1], x[..., 2], x[..., 3])[1]
        d[..., 1] = x[..., 4]
        d[..., 2], d[..., 3], d[..., 4] = self.body_accelerations(x)
        if (i_d := self._opt("dist_u")) is not None:
            d[..., i_d:i_d + 3] = -x[..., i_d:i_d + 3] / self.tau_d
        if (i_r := self._opt("lag_uc_rate")) is not None and self.tau > 0.0:
            i_lag, k, v = self.lo.index("lag_uc"), 12.0 / self.tau**2, (x[..., 2] + x[..., 4] * self.p.z_c, x[..., 3])
            for a in (0, 1):  # lag' = rate, rate' = (12 / tau^2) (v - lag - (tau / 2) rate)
                d[..., i_lag + a] = x[..., i_r + a]
                d[..., i_r + a] = k * (v[a] - x[..., i_lag + a] - 0.5 * self.tau * x[..., i_r + a])
        elif (i_lag := self._opt("lag_uc")) is not None and self.tau > 0.0:
            k = 2.0 / self.tau
            d[..., i_lag] = k * (x[..., 2] + x[..., 4] * self.p.z_c - x[..., i_lag])
            d[..., i_lag + 1] = k * (x[..., 3] - x[..., i_lag + 1])
        if (i_w := self._opt("wind_up")) is not None:  # u, w relative to the air; wind_up up
            d[..., 0] += x[..., i_w]
            d[..., i_w] = -x[..., i_w] / self.tau_wind
        return d

    def propagate(self, x: np.ndarray, dt: float) -> np.ndarray:
        n = max(1, math.ceil(dt / self.max_step - 1e-9))
        h, y, f = dt / n, x.copy(), self.derivative
        for _ in range(n):
            k1 = f(y)
            if self.heun:
                y = y + (0.5 * h) * (k1 + f(y + h * k1))
                continue
            k2 = f(y + 0.5 * h * k1)
            k3 = f(y + 0.5 * h * k2)
            y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + f(y + h * k3))
        return y

    def measure(self, x: np.ndarray, sensor: str, theta_measured: float) -> np.ndarray:
        lo, th = self.lo, x[..., 1]
        if sensor == "accel":
            f = specific_force_body(th, x[..., 2], x[..., 3], x[..., 4], *self.body_accelerations(x),
                                    self.point, self.p.g)
            i = lo.index("accel_bias_x")
            return np.stack([f[0] + x[..., i], f[2] + x[..., i + 1]], axis=-1)
        if sensor == "gyro":
            i_s = self._opt("gyro_scale")
            q = x[..., 4] if i_s is None else (1.0 + x[..., i_s]) * x[..., 4]
            return np.stack([q + x[..., lo.index("gyro_bias")]], axis=-1)
        if sensor == "baro":
            h = x[..., 0] + self.point[0] * np.sin(th) - self.point[2] * np.cos(th)
            return np.stack([atmosphere.pressure_clamped(h) + x[..., lo.index("baro_bias")]], axis=-1)
        return np.stack([np.mod(th - theta_measured + np.pi, 2.0 * np.pi) - np.pi], axis=-1)


@pytest.mark.parametrize("options", [
    {}, {"model.apparent_mass": "system"}, {"model.time_lag": "pade"},
    {"model.time_lag": "pade", "model.pade_order": 2}, {"model.integrator": "heun"},
    {"model.vertical_wind": True, "model.time_lag": "pade", "wind.tau_s": 3.0},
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
    if lo.has("wind_up"):
        xs[:, lo.index("wind_up")] = rng.normal(0.0, 1.0, 40)
    if lo.has("lag_uc_rate"):
        xs[:, lo.index("lag_uc_rate")] = rng.normal(0.0, 2.0, 40)
        xs[:, lo.index("lag_w_rate")] = rng.normal(0.0, 2.0, 40)
    oracle = NumpyModel(est, system)
    for dt in (0.0025, 0.013):
        np.testing.assert_allclose(est.model.propagate(xs, dt), oracle.propagate(xs, dt),
                                   rtol=1e-12, atol=1e-10)
    for sensor, theta in (("accel", 0.0), ("gyro", 0.0), ("baro", 0.0), ("orientation", 3.0)):
        np.testing.assert_allclose(est.model.measure(xs, sensor, theta), oracle.measure(xs, sensor, theta),
                                   rtol=1e-12, atol=1e-9, err_msg=sensor)
