"""The vertical-wind state ``wind_up`` of the planar filter (``model.vertical_wind``).

A calm-air synthetic drop whose barometer sees the store carried by a steady vertical wind W: a
uniform, constant wind leaves the air-relative motion and the accelerometer's inertial
acceleration as they are and moves the altitude by W t (the density change of W t, 0.3 % at
most here, is left out). The filter with the state recovers W and the inertial descent rate
within their sigmas; the compiled kernel and the filterpy reference agree with the state on.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.jit import AVAILABLE
from parachute_ros.core.model import atmosphere
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba not installed")
WIND_UP = -1.5  # m/s, a downdraft
ON = EstimatorConfig.defaults().with_updates({"model.vertical_wind": True})


def _in_wind(samples: list[Any], wind_up: float) -> list[Any]:
    """The barometer samples of the store carried by ``wind_up`` (m/s, up) from t = 0."""
    out = []
    for s in samples:
        if isinstance(s, BaroSample):
            h = float(atmosphere.altitude_from_pressure(s.pressure_pa))
            s = replace(s, pressure_pa=float(s.pressure_pa * atmosphere.pressure(h + wind_up * s.t)
                                              / atmosphere.pressure(h)))
        out.append(s)
    return out


@pytest.fixture(scope="module")
def drop() -> Any:
    return make_drop("cruciform_4to1", duration_s=30.0, seed=4)


@pytest.mark.parametrize("mode", ["imu_baro", "baro_only"])
def test_a_steady_vertical_wind_is_recovered_within_its_sigma(drop: Any, mode: str) -> None:
    res = run_offline(_in_wind(drop.samples, WIND_UP), drop.filter_system, ON.with_updates({"mode": mode}))
    c, t = res.columns, res.t
    late = t > 15.0
    assert res.health["resets"] == 0 and np.count_nonzero(late) > 500
    sink_air = np.interp(t, drop.truth["t"], drop.truth["descent_rate"])  # calm-air truth: relative to the air
    err = c["descent_rate"] - (sink_air - WIND_UP)  # the inertial rate the barometer sees
    assert np.all(np.abs(err[late]) < 2.0 * c["descent_rate_std"][late])
    assert abs(float(np.mean(err[late]))) < 0.1
    # a steady wind and the drag scale move the sink alike; the Gauss-Markov prior (mean 0) hands
    # part of a lasting wind to the drag scale, within the wind's sigma
    wind = float(np.mean(c["wind_up"][late]))
    assert abs(wind - WIND_UP) < 2.0 * float(np.mean(c["wind_up_std"][late]))
    assert wind < -0.5  # the downdraft is seen, not only allowed for
    assert np.all(c["wind_up_std"][late] < ON.wind.up_std)  # the data narrowed the prior
    # the sink relative to the air is the inertial descent rate plus the wind
    np.testing.assert_allclose(c["air_descent_rate"], c["descent_rate"] + c["wind_up"], atol=1e-9)


@pytest.mark.parametrize("mode", [
    pytest.param("imu_baro", marks=pytest.mark.xfail(strict=True, reason=(
        "the accelerometer's drag and the constant apparent mass pin u, w tighter than the model "
        "error allows: the sink relative to the air is off by 0.21 m/s against a sigma of 0.09"))),
    "baro_only"])
def test_the_sink_relative_to_the_air_is_recovered_within_its_sigma(drop: Any, mode: str) -> None:
    res = run_offline(_in_wind(drop.samples, WIND_UP), drop.filter_system, ON.with_updates({"mode": mode}))
    c, t = res.columns, res.t
    late = t > 15.0
    sink_air = np.interp(t, drop.truth["t"], drop.truth["descent_rate"])
    air_err = float(np.mean(c["air_descent_rate"][late] - sink_air[late]))
    assert abs(air_err) < 2.0 * float(np.mean(c["air_descent_rate_std"][late]))


def test_without_the_state_the_drop_has_no_wind_columns(drop: Any) -> None:
    off = ON.with_updates({"model.vertical_wind": False})
    res = run_offline(_in_wind(drop.samples[:600], WIND_UP), drop.filter_system, off)
    assert "wind_up" not in res.columns and "air_descent_rate" not in res.columns
    assert "wind_up" not in DescentEstimator(drop.filter_system, off).layout.names


def test_the_state_sits_before_the_sensor_biases_with_its_prior_and_noise(drop: Any) -> None:
    cfg = ON.with_updates({"wind.up_std": 0.5, "wind.tau_s": 20.0})
    est = DescentEstimator(drop.filter_system, cfg)
    names = est.layout.names
    i = names.index("wind_up")
    assert i < est.layout.dynamic == names.index("gyro_bias")
    assert est.model.filter.qdiag[i] == pytest.approx(0.5**2 * 2.0 / 20.0)  # Gauss-Markov driving density
    first = next(e for s in drop.samples[:20]
                 if (e := est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)) is not None)
    assert first.source == "init" and first.parameters["wind_up"] == 0.0
    assert first.parameters["wind_up_std"] == pytest.approx(0.5, rel=1e-3)
    est.reset("test")  # every re-initialisation starts the wind from its prior again
    again = next(e for s in drop.samples[20:60]
                 if (e := est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)) is not None)
    assert again.source == "init" and again.parameters["wind_up_std"] == pytest.approx(0.5, rel=1e-3)


def test_compiled_equals_the_filterpy_reference_with_the_wind_state(drop: Any) -> None:
    samples = _in_wind(drop.samples[:150], WIND_UP)
    outs = []
    for backend in ("compiled", "reference"):
        est = DescentEstimator(drop.filter_system, ON, backend=backend)
        outs.append(([est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s) for s in samples],
                     est))
    (a, ea), (b, eb) = outs
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    assert len(pairs) > 100 and sum(x is None for x in a) == sum(y is None for y in b)
    worst = max(abs(x.row()[k] - y.row()[k]) for x, y in pairs for k in x.row())
    assert worst < 1e-6
    assert max(abs(x.parameters["wind_up"] - y.parameters["wind_up"]) for x, y in pairs) < 1e-6
    np.testing.assert_allclose(ea.P, eb.P, rtol=1e-6, atol=1e-9)


def test_the_descent_rate_is_the_sink_minus_the_wind_with_their_correlation() -> None:
    from parachute_ros.core.estimation.outputs import make_estimate
    from parachute_ros.core.estimation.state import StateLayout

    layout = StateLayout.build(imu=False, baro=True, drag_scale=False, lag=False, wind_up=True)
    assert layout.names == ("altitude", "theta", "u", "w", "q", "wind_up", "baro_bias")
    x = np.array([900.0, 0.1, 0.5, 7.0, 0.0, -0.8, 12.0])
    P = np.diag([4.0, 0.0025, 0.04, 0.09, 1e-4, 0.25, 9.0])
    P[3, 5] = P[5, 3] = 0.12  # w and wind_up move together: the barometer sees their difference
    e = make_estimate(1.0, x, P, layout, 0.3, nis={}, accepted=True, source="baro")
    s, c = np.sin(0.1), np.cos(0.1)
    assert e.descent_rate == pytest.approx(-0.5 * s + 7.0 * c + 0.8, abs=1e-12)
    jac = np.array([0.0, -0.5 * c - 7.0 * s, -s, c, 0.0, -1.0, 0.0])
    assert e.descent_rate_std == pytest.approx(float(np.sqrt(jac @ P @ jac)), rel=1e-12)
    assert e.descent_rate_std < np.sqrt(c * c * 0.09 + 0.25)  # the correlation narrows it
    assert (e.parameters["wind_up"], e.parameters["wind_up_std"]) == (-0.8, 0.5)
    msgs = pytest.importorskip("parachute_ros.ros.estimate_message")
    from parachute_ros.ros.conversions import time_msg

    m = msgs.descent_estimate(e, time_msg(1_000_000_000), world_frame="odom", child_frame="base_link",
                              system_name="default", mode="baro_only",
                              state=msgs.FilterState(layout.names, x, P), resets=0)
    assert (m.wind.x, m.wind.y, m.wind.z, m.wind_sigma.z) == (0.0, 0.0, -0.8, 0.5)
    assert m.wind_sigma.x == m.wind_sigma.y == msgs.NOT_ESTIMATED
    assert m.descent_rate == e.descent_rate  # -d(altitude)/dt, the inertial rate
