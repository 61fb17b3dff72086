"""The sensor calibration a descent filter takes from the still stretch before the release
(core/sensors/still_record.py, core/estimation/still_calibration.py; issue 18).

The stream: 10 s hanging still at 1000 m, then the drop (core.simulation of cruciform_4to1), white
sensor noise 3x the configured per-sample noise, a constant gyro bias of 0.5 deg/s on every axis,
no covariance in the samples (the configured noise is the filter's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pytest

from parachute_ros.bag.synthetic import with_still
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.estimation.still_calibration import release_calibration
from parachute_ros.core.estimation3d.live import LiveEstimator3D
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import (
    gyro_body,
    imu_point_body,
    sensor_from_body,
    specific_force_body,
    to_sensor,
)
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.series import SampleSeries
from parachute_ros.core.sensors.still_record import StillCalibration, StillRecord, calibrate_still
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

CFG = EstimatorConfig.defaults()
NOISE_FACTOR = 3.0
BIAS_RPS = math.radians(0.5)
Sample = ImuSample | BaroSample


@lru_cache(maxsize=4)
def _stream(still_s: float, duration_s: float = 5.0, preset: str = "cruciform_4to1", seed: int = 4
            ) -> tuple[System, tuple[Sample, ...], dict[str, float], float]:
    """(system, samples in stamp order, true per-sample noise by parameter, true pitch-rate bias
    rad/s); IMU 100 Hz, barometer 50 Hz, the release at t = 0."""
    system = load_system(preset)
    sim = simulate(system, SimulationOptions(duration_s=duration_s, altitude_m=1000.0, initial_pitch_deg=10.0,
                                             output_dt_s=0.01, ground_altitude_m=None))
    c = with_still(dict(sim.columns), still_s, 0.01)
    t = c["t"]
    r_sb, point = sensor_from_body(system), imu_point_body(system)
    f = to_sensor(r_sb, specific_force_body(c["theta"], c["u"], c["w"], c["q"], c["u_dot"], c["w_dot"],
                                            c["q_dot"], point, system.gravity_mps2)).T
    w = to_sensor(r_sb, gyro_body(c["q"])).T
    truth = {k: NOISE_FACTOR * float(CFG[k]) for k in ("accel.noise_std", "gyro.noise_std", "baro.noise_std")}
    rng = np.random.default_rng(seed)
    bias = np.full(3, BIAS_RPS)
    a = f + rng.normal(0.0, truth["accel.noise_std"], f.shape)
    g = w + bias + rng.normal(0.0, truth["gyro.noise_std"], w.shape)
    h = c["altitude"] + point[0] * np.sin(c["theta"]) - point[2] * np.cos(c["theta"])
    tb = np.arange(t[0], t[-1] + 1e-9, 0.02)
    p = np.interp(tb, t, atmosphere.pressure_clamped(h)) + rng.normal(0.0, truth["baro.noise_std"], tb.size)
    out: list[Sample] = [ImuSample(t=float(t[i]), accel=(float(a[i, 0]), float(a[i, 1]), float(a[i, 2])),
                                   gyro=(float(g[i, 0]), float(g[i, 1]), float(g[i, 2]))) for i in range(t.size)]
    out += [BaroSample(t=float(tb[i]), pressure_pa=float(p[i])) for i in range(tb.size)]
    out.sort(key=lambda s: (s.t, isinstance(s, BaroSample)))
    return system, tuple(out), truth, float((r_sb.T @ bias)[1])


@dataclass
class Run:
    est: Any
    after: tuple[float, float] | None  # the filter's gyro bias and its std right after the release
    nis: dict[str, list[float]]  # NIS by sensor of the estimates from 0.5 s after the release on


def _run(est: Any, samples: tuple[Sample, ...]) -> Run:
    out = Run(est, None, {"accel": [], "gyro": [], "baro": []})
    for s in samples:
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if e is None:
            continue
        if (e.source == "init" and est.health()["still_entries"] == 1 and out.after is None
                and "gyro_bias" in est.layout.names):
            i = est.layout.index("gyro_bias")
            out.after = (float(est.x[i]), math.sqrt(float(est.P[i, i])))
        if e.t > 0.5:
            for sensor, value in e.nis.items():
                out.nis[sensor].append(value)
    return out


def _in_band(values: list[float], dof: int) -> float:
    lo, hi = chi2_band(dof, 0.95)
    v = np.array(values)
    return float(np.mean((v > lo) & (v < hi)))


@pytest.fixture(scope="module")
def released() -> Run:
    system, samples, _, _ = _stream(10.0)
    return _run(DescentEstimator(system, CFG), samples)


def test_the_release_takes_the_noise_and_the_gyro_bias_of_the_still_stretch(released: Run) -> None:
    est, after = released.est, released.after
    _, _, truth, bias_truth = _stream(10.0)
    cal = est.health()["calibration"]
    assert cal["status"] == "applied" and cal["kept"] == {}
    assert 7.5 < cal["still_s"] < 10.0  # the monitor holds after its 2 s window, up to the release
    for key, value in truth.items():
        assert est.cfg[key] == cal["applied"][key]
        assert abs(float(est.cfg[key]) / value - 1.0) < 0.2, key  # within 20 % of the truth
    assert "accel.noise_std 0.15" in cal["text"] and "(was 0.05)" in cal["text"]
    assert after is not None
    bias, std = after
    assert abs(bias - bias_truth) < 2.0 * std and std < 5e-4  # initial.gyro_bias_std: 0.01 rad/s
    assert cal["gyro_bias_rps"] == pytest.approx(bias, abs=1e-12)  # the filter's, reported
    assert cal["gyro_bias_std_rps"] == pytest.approx(std, rel=0.01)
    assert "rad/s (std 0.00031) from the still stretch's mean rate" in cal["text"]


def test_the_calibrated_filter_is_consistent_where_the_configured_one_is_not(released: Run) -> None:
    """After the release (from 0.5 s on): with the configured noise, a third of the true one, the
    mean NIS is about 3^2 times its dimension and 30-60 % of the values lie in the 95 % band;
    with the still stretch's noise the mean NIS is its dimension and 95 % lie in the band."""
    system, samples, _, _ = _stream(10.0)
    fixed = _run(DescentEstimator(system, CFG.with_updates({"still.calibrate": "off"})), samples)
    assert fixed.est.health()["calibration"]["status"] == "off"
    assert fixed.est.cfg.gyro.noise_std == CFG.gyro.noise_std
    for sensor, dof in (("accel", 2), ("gyro", 1), ("baro", 1)):
        on, off = released.nis[sensor], fixed.nis[sensor]
        assert len(on) == len(off) > 200, sensor
        assert _in_band(off, dof) < 0.6 and _in_band(on, dof) > 0.9, sensor
        assert float(np.mean(off)) > 4.0 * dof and abs(float(np.mean(on)) / dof - 1.0) < 0.15, sensor


def test_the_offline_run_calibrates_at_the_same_sample(released: Run) -> None:
    """run_series (compiled blocks after the release, their R computed again) = the live path."""
    system, samples, _, _ = _stream(10.0)
    res = run_offline(list(samples), system, CFG)
    live = released.est.health()
    assert res.health["calibration"] == live["calibration"]
    for sensor in ("accel", "gyro", "baro"):
        a, b = res.health["sensors"][sensor], live["sensors"][sensor]
        assert (a["accepted"], a["rejected"]) == (b["accepted"], b["rejected"]), sensor


def test_a_short_still_stretch_keeps_the_configured_noise_and_says_why() -> None:
    system, samples, _, _ = _stream(4.0, duration_s=1.0)
    est = DescentEstimator(system, CFG)
    _run(est, samples)
    cal = est.health()
    assert cal["still_entries"] == 1
    assert cal["calibration"]["status"] == "not_applied"
    # 4 s less the monitor's 2 s window, and the 0.2 s the drop takes to break the still criteria
    assert cal["calibration"]["text"].startswith("still stretch 2.2 s < 5 s: the configured noise is kept; gyro bias")
    assert est.cfg == CFG


def test_barometer_only_calibrates_the_barometer_and_imu_only_has_no_still_state() -> None:
    system, samples, truth, _ = _stream(10.0, duration_s=1.0)
    est = DescentEstimator(system, CFG.with_updates({"mode": "baro_only"}))
    _run(est, samples)
    cal = est.health()["calibration"]
    assert cal["status"] == "applied" and set(cal["applied"]) == {"baro.noise_std"}
    assert abs(est.cfg.baro.noise_std / truth["baro.noise_std"] - 1.0) < 0.2
    assert est.cfg.accel.noise_std == CFG.accel.noise_std
    imu_only = DescentEstimator(system, CFG.with_updates({"mode": "imu_only"})).health()["calibration"]
    assert imu_only == {"status": "off", "text": "no still state (still.enabled false, or no barometer: imu_only)"}


def test_a_gently_swaying_store_gives_the_noise_of_its_sensors() -> None:
    """A 0.5 Hz sway of 0.03 rad/s (inside the still criteria): the Allan deviation at 1-4
    samples does not see it."""
    rec = StillRecord()
    rng = np.random.default_rng(2)
    for k in range(1000):
        t = 0.01 * k
        sway = 0.03 * math.sin(math.pi * t)
        f = 9.80665 * np.array([math.sin(0.1 * math.cos(math.pi * t)), 0.0, 1.0])
        rec.add_imu(t, f + rng.normal(0.0, 0.05, 3), np.array([0.0, sway, 0.0]) + rng.normal(0.0, 0.003, 3))
        if k % 2 == 0:
            rec.add_baro(t, 89874.0 + 0.5 * math.sin(math.pi * t) + rng.normal(0.0, 3.0))
    cal = calibrate_still(rec, use_imu=True, use_baro=True)
    assert cal.ok
    for key, value in (("accel.noise_std", 0.05), ("gyro.noise_std", 0.003), ("baro.noise_std", 3.0)):
        assert abs(cal.values[key] / value - 1.0) < 0.2, key


def test_bad_still_samples_and_user_values_leave_the_configured_noise() -> None:
    rec = StillRecord()
    rng = np.random.default_rng(1)
    for k in range(800):  # a quieter IMU and barometer than configured
        rec.add_imu(0.01 * k, np.array([0.0, 0.0, 9.80665]) + rng.normal(0.0, 0.03, 3), rng.normal(0.0, 0.002, 3))
        if k % 2 == 0:
            rec.add_baro(0.01 * k, 89874.0 + rng.normal(0.0, 2.0))
    good = calibrate_still(rec, use_imu=True, use_baro=True)
    assert good.ok and good.seconds == pytest.approx(7.99)
    assert good.values["gyro.noise_std"] == pytest.approx(0.002, rel=0.2)
    rec.add_imu(8.0, np.array([math.nan, 0.0, 9.8]), np.zeros(3))
    assert calibrate_still(rec, use_imu=True, use_baro=True).text == "non-finite samples in the still stretch"
    # the default (raise): the configured noise is the floor; replace: the still stretch's
    cfg, report = release_calibration(good, CFG, sensors=("accel", "gyro", "baro"), user_noise=(),
                                      message_covariance={})
    assert cfg is CFG and report["status"] == "kept" and report["applied"] == {}
    assert report["kept"]["accel.noise_std"].endswith("is not above it (still.calibrate raise)")
    replace = CFG.with_updates({"still.calibrate": "replace"})
    cfg, report = release_calibration(good, replace, sensors=("accel", "gyro", "baro"), user_noise=(),
                                      message_covariance={})
    assert report["status"] == "applied" and cfg.gyro.noise_std == good.values["gyro.noise_std"]
    # a parameter the user gave and a sensor whose messages carry a covariance keep their values
    cfg, report = release_calibration(good, replace, sensors=("accel", "gyro", "baro"), user_noise={"gyro.noise_std"},
                                      message_covariance={"baro": True})
    assert report["status"] == "applied" and set(report["applied"]) == {"accel.noise_std"}
    assert report["kept"] == {"gyro.noise_std": "given by the user",
                              "baro.noise_std": "the messages give their own covariance"}
    assert cfg.gyro.noise_std == CFG.gyro.noise_std and cfg.baro.noise_std == CFG.baro.noise_std
    # a value outside the parameter's range is refused with the parameter's message
    wild = StillCalibration(True, "test", 8.0, {"baro.noise_std": 1e6})
    cfg, report = release_calibration(wild, CFG, sensors=("baro",), user_noise=(), message_covariance={})
    assert cfg is CFG and report["status"] == "not_applied"
    assert report["text"].startswith("parameter 'baro.noise_std': got 1000000.0; allowed")
    # and the record keeps the newest 60 s only
    for k in range(7000):
        rec.add_baro(10.0 + 0.01 * k, 89874.0)
    assert rec.baro()[0, 0] == pytest.approx(10.0 + 0.01 * 6999 - 60.0, abs=0.011)


def test_the_spatial_filter_takes_the_still_stretch_noise_too() -> None:
    system, samples, truth, _ = _stream(10.0, duration_s=1.0, preset="default")
    est = LiveEstimator3D(system, CFG)
    for s in samples:
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
    cal = est.health()["calibration"]
    assert cal["status"] == "applied" and est.health()["resets"] == 0
    for key, value in truth.items():
        assert abs(float(est.cfg[key]) / value - 1.0) < 0.2, key
    np.testing.assert_allclose(cal["gyro_bias_rps"], BIAS_RPS, atol=3.0 * cal["gyro_bias_std_rps"])


def test_estimate_does_not_calibrate_again_at_a_release_unless_asked() -> None:
    from types import SimpleNamespace

    from parachute_ros.cli.estimate_real import apply_sensors

    system, samples, _, _ = _stream(4.0, duration_s=1.0)
    series = SampleSeries.from_samples(list(samples))
    for param, want in (([], "off"), (["still.calibrate=replace"], "raise")):
        args = SimpleNamespace(param=param, overrides=[], sensors=None, no_calibrate=True)
        _, cfg, _, info = apply_sensors(args, series, CFG, [system], None, 0.0)
        assert cfg.still.calibrate == want and info == {"source": "none (--no-calibrate)"}


# ---- the node, in this process ---------------------------------------------------------------
def test_user_noise_is_a_value_other_than_the_default() -> None:
    from parachute_ros.ros.descent_estimator import user_noise

    given = {"gyro.noise_std": 0.003, "accel.noise_std": 0.1, "baro.noise_std": 3, "mode": "imu_baro"}
    assert user_noise(given) == {"accel.noise_std"}  # config/estimator.yaml's defaults are not the user's


def test_the_node_reports_the_calibration_and_keeps_a_noise_parameter_given(capfd: pytest.CaptureFixture[str]
                                                                            ) -> None:
    import rclpy
    from nodes_harness import use_test_domain
    from rclpy.parameter import Parameter
    from reliability_harness import baro_msg, imu_msg

    from parachute_ros.ros.descent_estimator import DescentEstimatorNode

    _, samples, truth, bias_truth = _stream(10.0, duration_s=1.0)
    use_test_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    node = DescentEstimatorNode(context=ctx, parameter_overrides=[Parameter("gyro.noise_std", value=0.02)])
    try:
        before = dict(node._filter_status().values)
        assert before["calibration.status"] == "waiting"
        for s in samples:
            node._on_message(*(("imu", imu_msg(s)) if isinstance(s, ImuSample) else ("baro", baro_msg(s))), {})
            node._flush()
        node._process(node.merger.drain())
        values = dict(node._filter_status().values)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert values["state"] == "descent" and values["calibration.status"] == "applied"
    assert 7.5 < float(values["calibration.still_s"]) < 10.0
    for key in ("accel.noise_std", "baro.noise_std"):
        assert abs(float(values[f"calibration.applied.{key}"]) / truth[key] - 1.0) < 0.2, key
    assert values["calibration.kept.gyro.noise_std"] == "given by the user"
    assert abs(float(values["calibration.gyro_bias_rps"]) - bias_truth) < 1e-3
    assert "calibration.applied.gyro.noise_std" not in values
    assert node.estimator.cfg.gyro.noise_std == 0.02
    err = capfd.readouterr().err
    assert "still-stretch calibration applied: noise from" in err and "gyro.noise_std kept: given by the user" in err
