"""The estimator never raises and never returns NaN: bad samples, resets, repairs, gating, modes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from estimator_data import Drop, make_drop
from hypothesis import given, settings
from hypothesis import strategies as st

from parachute_ros.core.estimation import DescentEstimator, Estimate, EstimatorConfig
from parachute_ros.core.estimation.outputs import is_finite
from parachute_ros.core.estimation.sensors import imu_measurements
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

CFG = EstimatorConfig.defaults()


@pytest.fixture(scope="module")
def drop() -> Drop:
    return make_drop("cruciform_4to1", duration_s=4.0, seed=5)


def feed(est: DescentEstimator, samples: list[ImuSample | BaroSample]) -> list[Estimate | None]:
    return [est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
            for s in samples]


def imu_and_baro(drop: Drop) -> tuple[list[ImuSample], list[BaroSample]]:
    imu = [s for s in drop.samples if isinstance(s, ImuSample)]
    baro = [s for s in drop.samples if isinstance(s, BaroSample)]
    return imu, baro


def test_nothing_before_the_first_baro_then_a_steady_descent_initialisation(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG)
    imu, baro = imu_and_baro(drop)
    assert est.process_imu(imu[0]) is None
    first = est.process_baro(baro[0])
    assert first is not None and first.source == "init" and est.initialized
    # altitude from the first pressure (through the atmosphere, lever arm), V0 at that altitude
    assert first.altitude == pytest.approx(drop.truth["altitude"][0], abs=30.0)
    assert first.speed == pytest.approx(drop.filter_system.derived(altitude_m=1000).V0, rel=0.01)
    assert 3 * first.altitude_std > abs(first.altitude - drop.truth["altitude"][0])
    # the tilt through the model's specific force, not the raw accelerometer direction
    assert abs(first.theta - drop.truth["theta"][0]) < 3 * first.theta_std
    assert est.health()["sensors"]["accel"]["rejected"] == {"before_init": 1}


@pytest.mark.parametrize("std_deg", [0.0, 10.0])
def test_the_initial_velocity_direction_has_its_own_uncertainty(drop: Drop, std_deg: float) -> None:
    """P0 gives the flight-path angle gamma = theta + atan2(u, w) (velocity of O from the vertical)
    the std initial.flight_path_std_deg, independent of the tilt: a filter started in a swinging
    descent must not take the velocity for vertical (with 0, theta followed the angle of attack
    and locked in a wrong tilt: msg_docs/estimator.md)."""
    est = DescentEstimator(drop.filter_system, CFG.with_updates({"initial.flight_path_std_deg": std_deg}))
    imu, baro = imu_and_baro(drop)
    est.process_imu(imu[0])
    assert est.process_baro(baro[0]) is not None
    x, P, lay = est.x, est.P, est.layout
    assert x is not None and P is not None
    u, w = x[lay.u], x[lay.w]
    grad = np.zeros(lay.n)
    grad[lay.theta] = 1.0
    grad[lay.u], grad[lay.w] = w / (u * u + w * w), -u / (u * u + w * w)
    gamma_std = math.degrees(math.sqrt(grad @ P @ grad))
    assert gamma_std == pytest.approx(std_deg, abs=0.01)
    # the tilt keeps its own std (the velocity direction is a separate error source)
    assert math.degrees(math.sqrt(P[lay.theta, lay.theta])) == pytest.approx(
        CFG.initial.theta_std_deg, rel=1e-6)


def test_bad_samples_are_counted_by_reason_and_never_raise(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG)
    out = feed(est, drop.samples[:60])
    good = next(s for s in drop.samples[60:] if isinstance(s, ImuSample))
    b = next(s for s in drop.samples[60:] if isinstance(s, BaroSample))
    nan, inf = math.nan, math.inf
    bad_imu = [
        dataclasses.replace(good, accel=(nan, 0.0, 9.8)),
        dataclasses.replace(good, gyro=(0.0, inf, 0.0)),
        dataclasses.replace(good, accel=(1e4, 0.0, 0.0)),
        dataclasses.replace(good, accel_cov=(-1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0)),
        dataclasses.replace(good, gyro_cov=(nan,) * 9),
        dataclasses.replace(good, t=nan),
    ]
    bad_baro = [
        dataclasses.replace(b, pressure_pa=nan),
        dataclasses.replace(b, variance_pa2=-4.0),
        dataclasses.replace(b, pressure_pa=5.0e5),
    ]
    assert all(est.process_imu(s) is None for s in bad_imu)
    assert all(est.process_baro(s) is None for s in bad_baro)
    out += feed(est, [s for s in drop.samples[60:] if s.t <= b.t])
    late = [s for s in drop.samples[:60] if isinstance(s, ImuSample)][-2]
    assert est.process_imu(late) is None  # out of order
    assert est.process_baro(b) is None  # same stamp again
    out += feed(est, [s for s in drop.samples if s.t > b.t])
    h = est.health()
    assert h["sample_rejections"]["imu"] == {"non_finite": 3, "absurd_value": 1,
                                             "bad_covariance": 2, "out_of_order": 1}
    assert h["sample_rejections"]["baro"] == {"non_finite": 1, "bad_covariance": 1,
                                              "absurd_value": 1, "duplicate_stamp": 1}
    assert h["sensors"]["accel"]["rejected"]["out_of_order"] == 1
    assert h["sensors"]["baro"]["rejected"]["duplicate_stamp"] == 1
    assert h["resets"] == 0
    estimates = [e for e in out if e is not None]
    assert all(is_finite(e) for e in estimates) and len(estimates) > 500


def test_outliers_are_gated_and_a_lockout_resets(drop: Drop) -> None:
    cfg = CFG.with_updates({"gating.max_consecutive_rejections": 5, "baro.spike_pa": 0.0})
    est = DescentEstimator(drop.filter_system, cfg)
    feed(est, drop.samples[:200])
    baro = [s for s in drop.samples[200:] if isinstance(s, BaroSample)]
    spike = dataclasses.replace(baro[0], pressure_pa=baro[0].pressure_pa + 3000.0)
    e = est.process_baro(spike)
    assert e is not None and not e.accepted and e.nis["baro"] > 100.0
    assert est.health()["sensors"]["baro"]["rejected"]["gated"] == 1
    for s in baro[1:5]:
        est.process_baro(dataclasses.replace(s, pressure_pa=s.pressure_pa + 3000.0))
    h = est.health()
    assert h["reset_reasons"] == {"gating_lockout_baro": 1} and not est.initialized


def test_non_finite_state_resets_and_the_filter_reinitialises(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG)
    feed(est, drop.samples[:100])
    x = est.backend.x.copy()
    x[3] = math.nan
    est.backend.x = x
    assert feed(est, drop.samples[100:101]) == [None]
    assert est.health()["reset_reasons"] == {"non_finite_state": 1}
    out = [e for e in feed(est, drop.samples[101:]) if e is not None]
    assert out[0].source == "init" and all(is_finite(e) for e in out)
    assert est.health()["initializations"] == 2


def test_an_indefinite_covariance_is_repaired_and_counted(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG)
    feed(est, drop.samples[:100])
    P = est.backend.P.copy()
    P[1, 1] = -1e-3  # negative pitch variance
    est.backend.P = P
    ok = True
    try:
        out = [e for e in feed(est, drop.samples[100:]) if e is not None]
    except Exception:
        ok = False
    h = est.health()
    assert ok and (h["repairs"] >= 1 or h["resets"] >= 1)
    assert all(is_finite(e) for e in out)
    assert np.all(np.linalg.eigvalsh(est.P) > 0)


def test_a_time_gap_resets_and_explicit_reset_is_counted(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG.with_updates({"limits.max_gap_s": 1.0}))
    early = [s for s in drop.samples if s.t < 1.0]
    late = [s for s in drop.samples if s.t > 2.5]
    feed(est, early)
    out = feed(est, late)
    assert est.health()["reset_reasons"] == {"time_gap": 1}
    assert any(e is not None and e.source == "init" for e in out)
    est.reset("operator request")
    assert not est.initialized and est.health()["reset_reasons"]["operator request"] == 1


def test_measurement_covariance_from_the_sample_or_from_the_configuration(drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG)
    s = next(x for x in drop.samples if isinstance(x, ImuSample))
    given_cov = imu_measurements(s, est.frames, CFG)
    unknown = imu_measurements(dataclasses.replace(s, accel_cov=(0.0,) * 9, gyro_cov=None),
                               est.frames, CFG)
    var = s.accel_cov[0]  # type: ignore[index]
    model = 0.0  # the model error is carried by the dist states, not the accelerometer noise
    assert given_cov[0].R[0, 0] == pytest.approx(var + model)
    assert unknown[0].R[0, 0] == pytest.approx(CFG.accel.noise_std ** 2 + model)
    # the scale error is the consider state's (the default), not a per-sample variance ...
    assert CFG.model.consider_gyro_scale
    assert unknown[1].R[0, 0] == pytest.approx(CFG.gyro.noise_std ** 2)
    # ... or, without it, the white term (gyro.scale_error_std * rate)^2
    white = CFG.with_updates({"model.consider_gyro_scale": False})
    plain = imu_measurements(dataclasses.replace(s, accel_cov=(0.0,) * 9, gyro_cov=None),
                             est.frames, white)
    rate = float(plain[1].z[0])
    assert plain[1].R[0, 0] == pytest.approx(CFG.gyro.noise_std ** 2
                                             + (CFG.gyro.scale_error_std * rate) ** 2)


def test_baro_only_mode_ignores_the_imu_and_imu_only_mode_grows_altitude_uncertainty(
        drop: Drop) -> None:
    est = DescentEstimator(drop.filter_system, CFG.with_updates({"mode": "baro_only"}))
    out = [e for e in feed(est, drop.samples) if e is not None]
    assert not est.layout.has("gyro_bias") and est.health()["sample_rejections"]["imu"] == {
        "mode": sum(isinstance(s, ImuSample) for s in drop.samples)}
    assert abs(out[-1].descent_rate - drop.truth["descent_rate"][-1]) < 0.5
    cfg = CFG.with_updates({"mode": "imu_only", "initial.altitude_m": 1000.0,
                            "initial.altitude_std_m": 50.0})
    est = DescentEstimator(drop.filter_system, cfg)
    out = [e for e in feed(est, drop.samples) if e is not None]
    assert out[0].source == "init" and not est.layout.has("baro_bias")
    # without a barometer the altitude keeps its prior uncertainty (the density seen through
    # drag and apparent mass is confounded with the drag-scale and apparent-mass states)
    stds = np.array([e.altitude_std for e in out])
    assert np.min(stds) > 0.95 * stds[0]
    t = np.array([e.t for e in out])
    alt_err = np.array([e.altitude for e in out]) - np.interp(t, drop.truth["t"],
                                                               drop.truth["altitude"])
    assert np.all(np.abs(alt_err) < 3 * stds)
    err = np.array([e.descent_rate for e in out]) - np.interp(t, drop.truth["t"],
                                                               drop.truth["descent_rate"])
    sd = np.array([e.descent_rate_std for e in out])
    assert np.mean(np.abs(err) < 3 * sd) > 0.95


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(
    st.booleans(), st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.one_of(st.floats(-1e6, 2e5, width=32), st.just(math.nan), st.just(math.inf)),
    st.sampled_from([None, 0.0, -1.0, 4.0])), min_size=1, max_size=25))
def test_garbage_never_raises_nor_returns_non_finite(cases: list[tuple[bool, float, float,
                                                                        float | None]]) -> None:
    est = DescentEstimator(load_system("cruciform_4to1"), CFG)
    t = 0.0
    est.process_baro(BaroSample(t=t, pressure_pa=89875.0))
    for is_imu, dt, value, var in cases:
        t = t + (dt if math.isfinite(dt) else 0.01)
        if is_imu:
            e = est.process_imu(ImuSample(t=t, accel=(value * 1e-4, 0.0, -9.8),
                                          gyro=(0.0, value * 1e-6, 0.0)))
        else:
            e = est.process_baro(BaroSample(t=t, pressure_pa=value, variance_pa2=var))
        assert e is None or is_finite(e)

