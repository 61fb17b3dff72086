"""The offline fast path (series -> compiled runs of samples) equals the per-sample path.

``run_offline`` takes a :class:`SampleSeries` through ``stream.run_series`` (compiled runs of
ordinary samples, the per-sample path for the rest) and the baseline through
``baseline_series``; a live filter takes the same samples one by one through
``DescentEstimator.process_imu/process_baro`` and ``BaselineEstimator``. On a drop with every
kind of awkward sample the two give the same estimates, NIS, counts and resets.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig, blocks
from parachute_ros.core.estimation.outputs import FIELDS
from parachute_ros.core.evaluation.baseline import BaselineEstimator
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

CFG = EstimatorConfig.defaults()


def _cov(a: float, b: float, c: float) -> tuple[float, ...]:
    return (a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c)


def _awkward_samples() -> list[ImuSample | BaroSample]:
    """6 s of a seeded drop with refused, late, duplicate, gated, oriented samples and a gap."""
    samples = list(make_drop("cruciform_4to1", duration_s=6.0, seed=3).samples)
    out: list[ImuSample | BaroSample] = []
    n_imu = n_baro = 0
    for k, s in enumerate(samples):
        if isinstance(s, ImuSample):
            n_imu += 1
            if n_imu == 201:
                s = dataclasses.replace(s, accel=(math.nan, 0.0, 9.8))  # non_finite
            elif n_imu == 202:
                s = dataclasses.replace(s, accel_cov=_cov(1.0, -1.0, 1.0))  # bad
            elif n_imu == 203:
                s = dataclasses.replace(s, gyro=(0.0, 80.0, 0.0))  # absurd
            elif n_imu == 205:
                s = dataclasses.replace(s, accel=(s.accel[0] + 40.0, s.accel[1], s.accel[2]))
            elif n_imu == 207:
                s = dataclasses.replace(s, orientation=(0.0, 0.0, 0.0, 1.0),
                                        orientation_cov=_cov(1e-4, 1e-4, 1e-4))
            elif 220 <= n_imu < 230:
                s = dataclasses.replace(s, accel_cov=_cov(2e-3, 2e-3, 2e-3))
        else:
            n_baro += 1
            if n_baro == 110:
                s = dataclasses.replace(s, pressure_pa=5.0)  # absurd
            elif n_baro == 112:
                s = dataclasses.replace(s, variance_pa2=math.nan)  # bad covariance
        out.append(s)
        if k == 400:
            out.append(dataclasses.replace(s))  # duplicate stamp
        if k == 450:
            out.append(dataclasses.replace(s, t=s.t - 0.05))  # out of order
    # a 3 s gap (above limits.max_gap_s = 2 s): reset time_gap, re-initialisation
    t_cut = out[600].t
    return [s if s.t < t_cut else dataclasses.replace(s, t=s.t + 3.0) for s in out]


def _per_sample(samples: list[ImuSample | BaroSample]) -> tuple[list[Any], list[Any], Any]:
    est = DescentEstimator(make_drop("cruciform_4to1", duration_s=1.0).filter_system, CFG)
    base = BaselineEstimator(make_drop("cruciform_4to1", duration_s=1.0).filter_system, CFG)
    out, bout = [], []
    for s in samples:
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        b = base.process_imu(s) if isinstance(s, ImuSample) else base.process_baro(s)
        if e is not None:
            out.append(e)
        if b is not None:
            bout.append(b)
    return out, bout, est.health()


@pytest.fixture(scope="module")
def both() -> tuple[Any, Any, Any, Any]:
    samples = _awkward_samples()
    out, bout, health = _per_sample(samples)
    system = make_drop("cruciform_4to1", duration_s=1.0).filter_system
    return out, bout, health, run_offline(samples, system, CFG)


def test_the_awkward_drop_really_exercises_the_per_sample_cases(both: Any) -> None:
    _, _, health, _ = both
    # the first sample after the gap is refused until the next confirms the gap
    assert health["sample_rejections"]["imu"] == {"non_finite": 1, "bad_covariance": 1,
                                                  "absurd_value": 1, "stamp_jump_unconfirmed": 1}
    # samples 400 and 450 (a duplicate and a late copy) are barometer samples
    assert health["sample_rejections"]["baro"] == {
        "absurd_value": 1, "bad_covariance": 1, "duplicate_stamp": 1, "out_of_order": 1,
        "stamp_jump_unconfirmed": 1}
    assert health["reset_reasons"] == {"time_gap": 1} and health["initializations"] == 2
    assert health["sensors"]["accel"]["rejected"].get("gated", 0) >= 1
    assert health["sensors"]["orientation"]["accepted"] + sum(
        health["sensors"]["orientation"]["rejected"].values()) == 1


def test_fast_offline_estimates_equal_the_per_sample_estimates(both: Any) -> None:
    out, _, _, res = both
    assert res.t.size == len(out) > 500
    for name in ("t", *FIELDS, *(f"{f}_std" for f in FIELDS)):
        ref = np.array([e.row()[name] for e in out])
        assert np.max(np.abs(res.columns[name] - ref)) < 1e-9, name
    for sensor in ("accel", "gyro", "baro", "orientation"):
        ref = np.array([e.nis.get(sensor, np.nan) for e in out])
        got = res.columns[f"nis_{sensor}"]
        assert np.array_equal(np.isnan(ref), np.isnan(got)), sensor
        assert np.allclose(got[~np.isnan(got)], ref[~np.isnan(ref)], rtol=1e-9, atol=1e-12)
    assert np.array_equal(res.columns["accepted"], [1.0 if e.accepted else 0.0 for e in out])
    cov = np.array([np.reshape(e.covariance, (5, 5)) for e in out])
    assert np.max(np.abs(res.covariance - cov)) < 1e-12


def test_fast_offline_counts_equal_the_per_sample_counts(both: Any) -> None:
    _, _, health, res = both
    for key in ("samples", "sample_rejections", "resets", "reset_reasons", "repairs",
                "initializations", "last_stamp"):
        assert res.health[key] == health[key], key
    for sensor, h in health["sensors"].items():
        got = res.health["sensors"][sensor]
        assert (got["accepted"], got["rejected"], got["nis_count"]) == (
            h["accepted"], h["rejected"], h["nis_count"]), sensor
        if h["nis_mean"] is not None:
            assert got["nis_mean"] == pytest.approx(h["nis_mean"], rel=1e-9)


def test_fast_baseline_equals_the_per_sample_baseline(both: Any) -> None:
    _, bout, _, res = both
    assert res.baseline["t"].size == len(bout) > 500
    for name, col in res.baseline.items():
        ref = np.array([getattr(b, name) for b in bout])
        assert np.array_equal(np.isnan(ref), np.isnan(col)), name
        assert np.nanmax(np.abs(col - ref)) < 1e-9, name


def test_series_from_a_bag_is_in_the_order_of_read_samples(tmp_path: Path) -> None:
    from parachute_ros.bag.reader import read_samples, read_series
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.sensors.models import load_sensor_profile

    bag = tmp_path / "drop"
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=2.0, seed=1, imu_rate_hz=200.0))
    samples = read_samples(bag)
    series = read_series(bag)
    assert len(series) == len(samples) > 100
    kinds = [IMU if isinstance(s, ImuSample) else BAROMETER for s in samples]
    assert series.kind.tolist() == kinds
    assert np.array_equal(series.t, [s.t for s in samples])
    for k in (0, 1, len(samples) // 2, len(samples) - 1):
        assert series.sample(k) == dataclasses.replace(samples[k], frame_id=series.sample(k).frame_id)


def test_series_round_trips_samples() -> None:
    samples = _awkward_samples()[:400]
    series = SampleSeries.from_samples(samples)
    back = [series.sample(k) for k in range(len(series))]
    for a, b in zip(samples, back, strict=True):
        if isinstance(a, BaroSample) and a.variance_pa2 is not None and math.isnan(a.variance_pa2):
            assert isinstance(b, BaroSample) and b.variance_pa2 == math.inf  # still refused
            continue
        assert repr(b) == repr(dataclasses.replace(a, frame_id=b.frame_id))  # NaN-safe


def _offline_equals_per_sample(drop: Any, cfg: EstimatorConfig, names: tuple[str, ...], tol: float) -> Any:
    """run_offline of the drop; asserts its columns ``names`` equal the per-sample estimates to ``tol``."""
    est = DescentEstimator(drop.filter_system, cfg)
    out = [e for s in drop.samples if (e := est.process_imu(s) if isinstance(s, ImuSample)
                                       else est.process_baro(s)) is not None]
    res = run_offline(drop.samples, drop.filter_system, cfg)
    assert res.t.size == len(out) > 200
    for name in names:
        assert np.max(np.abs(res.columns[name] - [getattr(e, name) for e in out])) < tol, name
    return res


def test_offline_fast_path_with_the_consider_gyro_scale_equals_the_per_sample_path(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled offline loop (series columns, blocks) carries the consider state like the
    per-sample step: the gyro variance without the scale term, no gain for gyro_scale."""
    cfg = CFG.with_updates({"model.consider_gyro_scale": True})
    drop = make_drop("hemispherical", duration_s=2.0, seed=5)
    res = _offline_equals_per_sample(drop, cfg, ("theta", "theta_std", "q", "q_std"), 1e-9)
    calls = []
    real = blocks.run_block

    def counting(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(blocks, "run_block", counting)
    again = run_offline(drop.samples, drop.filter_system, cfg)
    assert calls and np.array_equal(again.columns["q_std"], res.columns["q_std"])  # the compiled loop ran
    plain = run_offline(drop.samples, drop.filter_system, CFG.with_updates({"model.consider_gyro_scale": False}))
    assert np.max(np.abs(plain.columns["q_std"] - res.columns["q_std"])) > 1e-5  # the model differs
