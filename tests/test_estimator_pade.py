"""The Pade lag of the filter (``model.time_lag: pade``, ``model.pade_order`` 1 or 2): the
realisation in the compiled kernel has the Pade transfer function, the compiled filter with the
second-order lag equals the filterpy reference, and the initial tilt sees the canopy velocity."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.jit import AVAILABLE
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body, to_sensor
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

TAU = 0.2  # s
CFG = EstimatorConfig.defaults().with_updates({
    "model.time_lag": "pade", "model.disturbance_states": False,
    "model.estimate_apparent_mass": False, "model.estimate_drag_scale": False})


def _estimator(order: int) -> DescentEstimator:
    system = load_system("cruciform_4to1", overrides={"time_lag": {"tau_s": TAU}})
    return DescentEstimator(system, CFG.with_updates({"model.pade_order": order}))


def _steady_state(est: DescentEstimator, *, theta_deg: float = 5.0, q: float = 0.1) -> np.ndarray:
    """A vertical descent at V0 at 1000 m, axis tilted ``theta_deg``, swinging at ``q`` rad/s;
    the lag states steady (at the canopy velocity, rates 0), the biases 0."""
    lo = est.layout
    v0 = est.system.derived(altitude_m=1000.0).V0
    x = np.zeros(lo.n)
    th = math.radians(theta_deg)
    x[lo.altitude], x[lo.theta], x[lo.u], x[lo.w], x[lo.q] = 1000.0, th, -v0 * math.sin(th), v0 * math.cos(th), q
    x[lo.index("lag_uc")], x[lo.index("lag_w")] = x[lo.u] + q * est.z_c, x[lo.w]
    return x


def _jacobian(est: DescentEstimator, x: np.ndarray, h: float = 1e-5, d: float = 1e-3) -> np.ndarray:
    """d(x')/dx of the compiled model: central differences of its propagation over +-h (time)
    and +-d (state)."""
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = d
        xs = np.stack([x + e, x - e])
        f = (est.model.propagate(xs, h) - est.model.propagate(xs, -h)) / (2.0 * h)
        cols.append((f[0] - f[1]) / (2.0 * d))
    return np.array(cols).T


def _pade(s: complex, order: int) -> complex:
    a = s * TAU / 2.0
    b = (s * TAU) ** 2 / 12.0 if order == 2 else 0.0
    return (1.0 - a + b) / (1.0 + a + b)


@pytest.mark.skipif(not AVAILABLE, reason="numba not installed")
def test_lag_realisations_have_the_pade_transfer_functions_and_phase() -> None:
    """From w to the lagged w the kernel realises (A, B) of the states and (C, D) of the
    aerodynamic velocity: H(i om) = D + C (i om - A)^-1 B is the Pade approximant of its order.
    The phase at om tau = 0.616 (the cruciform's oscillation at tau = 0.2 s): order 2 -0.61588,
    within 2e-4 rad of the delay's -0.616; order 1 -0.59756, 0.018 rad (6 ms) short."""
    est1, est2 = _estimator(1), _estimator(2)
    lo1, lo2 = est1.layout, est2.layout
    assert lo1.names[5:7] == ("lag_uc", "lag_w") and not lo1.has("lag_uc_rate")
    assert lo2.names[5:9] == ("lag_uc", "lag_w", "lag_uc_rate", "lag_w_rate")
    j1, j2 = _jacobian(est1, _steady_state(est1)), _jacobian(est2, _steady_state(est2))
    w, lw1, lw2, rw2 = lo1.w, lo1.index("lag_w"), lo2.index("lag_w"), lo2.index("lag_w_rate")
    g = j1[w, lw1] / 2.0  # d w' / d(aerodynamic w): order 1 lags 2 lag_w - w
    assert abs(g) > 0.1  # 1/s: the canopy's normal-force damping of w
    states = {1: [lw1], 2: [lw2, rw2]}
    for order, jac in {1: j1, 2: j2}.items():
        ix = states[order]
        a = jac[np.ix_(ix, ix)]
        b = jac[ix, w]
        c = jac[w, ix] / g
        d = (jac[w, w] - j1[w, w]) / g - 1.0  # the part of d w'/dw not through the lag: order 1's + g
        if order == 2:  # lagged w = w - tau lag_w_rate
            np.testing.assert_allclose(c, [0.0, -TAU], atol=1e-6)
            assert abs(d - 1.0) < 1e-6

        def response(om: float, a: np.ndarray = a, b: np.ndarray = b, c: np.ndarray = c,
                     d: float = d) -> complex:
            return complex(d + c @ np.linalg.solve(1j * om * np.eye(b.size) - a, b))

        for om in (0.5, 3.08, 10.0, 40.0):
            assert abs(response(om) - _pade(1j * om, order)) < 1e-6, (order, om)
        phase = float(np.angle(response(3.08)))
        assert phase == pytest.approx(-0.61588 if order == 2 else -0.59756, abs=1e-5)
    assert abs(-0.61588 + 3.08 * TAU) < 2e-4


def _steady_imu(est: DescentEstimator, theta_deg: float) -> tuple[ImuSample, BaroSample]:
    """The readings of the filter's own model (no biases) at the start of a vertical descent at
    V0 with the axis tilted ``theta_deg``, not swinging, at 1000 m."""
    lo = est.layout
    x = _steady_state(est, theta_deg=theta_deg, q=0.0)
    fx, fz = est.model.measure(x, "accel")
    f_s = to_sensor(sensor_from_body(est.system), np.array([fx, 0.0, fz]))
    p = float(atmosphere.pressure(x[lo.altitude] + est.imu_point[0] * math.sin(x[lo.theta])
                                  - est.imu_point[2] * math.cos(x[lo.theta])))
    return ImuSample(t=0.0, accel=tuple(f_s), gyro=(0.0, 0.0, 0.0)), BaroSample(t=0.0, pressure_pa=p)


@pytest.mark.parametrize("order", [1, 2])
def test_initial_tilt_with_lag_states_matches_a_steady_descent(order: int) -> None:
    """The tilt search at initialisation evaluates the accelerometer model with the lag states
    at the canopy velocity (steady): from the model's readings at 8 deg the filter starts at
    8 deg, its grid point (with the lag states at 0, order 1's lagged velocity 2 lag - v was -v,
    a canopy pushing the store down, and the search picked 5.75 deg)."""
    est = _estimator(order)
    imu, baro = _steady_imu(est, 8.0)
    est.process_baro(baro)
    est.process_imu(imu)
    assert est.initialized
    x = est.backend.x
    lo = est.layout
    assert math.degrees(x[lo.theta]) == pytest.approx(8.0, abs=1e-9)
    assert x[lo.index("lag_w")] == pytest.approx(x[lo.w])
    if order == 2:
        assert x[lo.index("lag_w_rate")] == 0.0


@pytest.mark.skipif(not AVAILABLE, reason="numba not installed")
def test_second_order_lag_compiled_equals_the_filterpy_reference_on_a_seeded_drop() -> None:
    drop = make_drop("cruciform_4to1", duration_s=1.0, seed=7, overrides={"time_lag": {"tau_s": TAU}})
    cfg = EstimatorConfig.defaults().with_updates({"model.time_lag": "pade", "model.pade_order": 2})
    runs: dict[str, tuple[list[Any], DescentEstimator]] = {}
    for backend in ("compiled", "reference"):
        est = DescentEstimator(drop.filter_system, cfg, backend=backend)
        runs[backend] = ([est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
                          for s in drop.samples], est)
    (a, ca), (b, rb) = runs["compiled"], runs["reference"]
    assert ca.layout.has("lag_w_rate") and ca.health()["resets"] == 0
    pairs = [(ea, eb) for ea, eb in zip(a, b, strict=True) if ea is not None and eb is not None]
    assert len(pairs) > 50 and sum(e is None for e in a) == sum(e is None for e in b)
    worst = max(max(abs(ea.row()[k] - eb.row()[k]) for k in ea.row()) for ea, eb in pairs)
    assert worst < 1e-6
    np.testing.assert_allclose(ca.backend.x, rb.backend.x, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(ca.backend.P, rb.backend.P, rtol=1e-6, atol=1e-9)
    assert abs(ca.backend.x[ca.layout.index("lag_w_rate")]) > 1e-4  # the rate states move


@pytest.mark.parametrize(("order", "integrator", "tau", "limit"), [
    (2, "rk4", 0.012, "0.009838"), (1, "heun", 0.009, "0.009"), (2, "heun", 0.015, "0.009397")])
def test_a_substep_the_lag_states_are_unstable_at_is_refused(order: int, integrator: str, tau: float,
                                                           limit: str) -> None:
    """RK4 / Heun amplify the lag's modes when h |s| leaves their stability region (order 2's
    poles are 1.7 times order 1's): the estimator refuses such a model.max_step_s by name."""
    system = load_system("cruciform_4to1", overrides={"time_lag": {"tau_s": tau}})
    cfg = CFG.with_updates({"model.pade_order": order, "model.integrator": integrator})
    with pytest.raises(ConfigError, match=re.escape(
            f"model.max_step_s: 0.01 s is above the largest stable substep {limit} s of the "
            f"order-{order} Pade lag with tau = {tau:g} s under {integrator}")):
        DescentEstimator(system, cfg)
    DescentEstimator(system, cfg.with_updates({"model.max_step_s": float(limit) * 0.99}))
