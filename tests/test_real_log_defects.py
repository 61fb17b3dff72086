"""Defects real logs showed (issue 18): reset storms, saturation, pressure spikes, rate changes,
strict JSON, plot ranges, the fused sensors reported, the log's own clock on the command line."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estimator_data import Drop, make_drop

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.cli.estimate_outputs import band_limits
from parachute_ros.cli.main import main
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.simulation.io import read_csv, strict_dumps

CFG = EstimatorConfig.defaults()


@pytest.fixture(scope="module")
def drop() -> Drop:
    return make_drop("cruciform_4to1", duration_s=10.0, seed=7)


def _feed(est: DescentEstimator, samples: list[ImuSample | BaroSample]) -> dict[str, Any]:
    for s in samples:
        if isinstance(s, ImuSample):
            est.process_imu(s)
        else:
            est.process_baro(s)
    return est.health()


def test_a_long_outlier_burst_resets_once(drop: Drop) -> None:
    """3 s of accelerometer outliers (+40 m/s^2, 300 samples at 100 Hz, default lockout after 200
    in a row): one reset. Before the fix the counter survived the reset and every later outlier
    reset the filter again (the measured 1 502 resets in 200 s); and the filter re-initialised
    from the outlier itself, so the clean samples after the burst locked it out once more."""
    burst = [dataclasses.replace(s, accel=(s.accel[0] + 40.0, s.accel[1], s.accel[2]))
             if isinstance(s, ImuSample) and 3.0 <= s.t < 6.0 else s for s in drop.samples]
    h = _feed(DescentEstimator(drop.filter_system, CFG), burst)
    assert h["reset_reasons"] == {"gating_lockout_accel": 1}
    assert h["sensors"]["accel"]["rejected"]["gated"] >= 200


def test_saturated_imu_samples_are_refused_with_their_reason(drop: Drop) -> None:
    """A gyro pinned at its range and an accelerometer clipping: refused as ``saturated`` by the
    per-sample and the offline (compiled-run) paths alike; no reset."""
    limit_g, limit_a = 3.0, 60.0
    pinned = []
    for s in drop.samples:
        if isinstance(s, ImuSample) and 4.0 <= s.t < 4.5:
            s = dataclasses.replace(s, gyro=(limit_g, s.gyro[1], s.gyro[2]))
        elif isinstance(s, ImuSample) and 5.0 <= s.t < 5.2:
            s = dataclasses.replace(s, accel=(s.accel[0], -limit_a, s.accel[2]))
        pinned.append(s)
    expected = sum(1 for a, b in zip(pinned, drop.samples, strict=True) if a is not b)
    cfg = CFG.with_updates({"gyro.saturation_rps": limit_g, "accel.saturation_mps2": limit_a})
    live = _feed(DescentEstimator(drop.filter_system, cfg), pinned)
    offline = run_offline(pinned, drop.filter_system, cfg).health
    for h in (live, offline):
        assert h["sample_rejections"]["imu"] == {"saturated": expected}
        assert h["sensors"]["gyro"]["rejected"]["saturated"] == expected
        assert h["resets"] == 0
    assert expected == 70  # 50 gyro + 20 accelerometer samples at 100 Hz
    off = run_offline(pinned, drop.filter_system, CFG).health  # without limits: fused
    assert "saturated" not in off["sample_rejections"]["imu"]


def test_pressure_spikes_are_refused_with_their_reason_and_cause_no_reset(drop: Drop) -> None:
    """An ejection charge: 0.3 s at +2 kPa then 0.1 s at -1.4 kPa in the bay (about 15 + 5
    samples at 50 Hz). Refused as ``pressure_spike`` (not ``gated``), the same count on both paths, no
    reset; the estimate after it is that of the clean run."""
    spiked = []
    for s in drop.samples:
        if isinstance(s, BaroSample) and 6.0 <= s.t < 6.3:
            s = dataclasses.replace(s, pressure_pa=s.pressure_pa + 2000.0)
        elif isinstance(s, BaroSample) and 6.3 <= s.t < 6.4:
            s = dataclasses.replace(s, pressure_pa=s.pressure_pa - 1400.0)
        spiked.append(s)
    expected = sum(1 for a, b in zip(spiked, drop.samples, strict=True) if a is not b)
    assert 18 <= expected <= 22
    live = _feed(DescentEstimator(drop.filter_system, CFG), spiked)
    res = run_offline(spiked, drop.filter_system, CFG)
    clean = run_offline(drop.samples, drop.filter_system, CFG)
    for h in (live, res.health):
        assert h["sample_rejections"]["baro"] == {"pressure_spike": expected}
        assert h["resets"] == 0 and "gated" not in h["sensors"]["baro"]["rejected"]
    assert res.columns["descent_rate"][-1] == pytest.approx(clean.columns["descent_rate"][-1], abs=0.05)
    off = CFG.with_updates({"baro.spike_pa": 0.0})  # without the test the gate refuses them
    assert run_offline(spiked, drop.filter_system, off).health["sensors"]["baro"]["rejected"]["gated"] >= 15


def test_a_lone_stamp_far_ahead_does_not_make_the_samples_before_it_spikes() -> None:
    from parachute_ros.core.sensors.spikes import SpikeDetector

    det = SpikeDetector(threshold_pa=EstimatorConfig.defaults().baro.spike_pa)
    t = 1000.0 + 0.04 * np.arange(50)  # 25 Hz at a steady 89 kPa
    assert not det.scan(t, np.full(t.size, 89000.0)).any()
    assert not det.check(float(t[-1]) + 2.3, 1000.0)  # wild stamp and pressure, no recent history
    later = float(t[-1]) + 0.04 * np.arange(1, 26)  # the stream goes on, stamped before it
    assert not det.scan(later, np.full(later.size, 89000.0)).any()
    # while a spike that really follows its history is still one
    assert det.check(float(later[-1]) + 0.04, 95000.0)


def test_a_rate_change_from_100_to_12_hz_needs_no_reset(drop: Drop) -> None:
    """Loggers drop from ~100 Hz to ~12 Hz after apogee: from t = 5 s every 8th IMU sample and
    every 4th barometer sample. No reset, the estimate follows on."""
    kept = []
    counts = {"imu": 0, "baro": 0}
    for s in drop.samples:
        kind = "imu" if isinstance(s, ImuSample) else "baro"
        counts[kind] += 1
        if s.t < 5.0 or counts[kind] % (8 if kind == "imu" else 4) == 0:
            kept.append(s)
    res = run_offline(kept, drop.filter_system, CFG)
    assert res.health["resets"] == 0
    t = res.t
    late = t > 8.0
    truth = np.interp(t[late], drop.truth["t"], drop.truth["descent_rate"])
    assert np.max(np.abs(res.columns["descent_rate"][late] - truth)) < 0.5


def test_strict_json_writes_null_for_nan_and_inf() -> None:
    text = strict_dumps({"a": math.nan, "b": np.float64(np.inf), "c": [np.nan, 1.5], "d": np.int64(3),
                         "e": np.array([1.0, np.nan]), "f": (np.bool_(True),)})

    def refuse(name: str) -> None:
        raise AssertionError(f"bare {name} in JSON")

    assert json.loads(text, parse_constant=refuse) == {"a": None, "b": None, "c": [None, 1.5], "d": 3,
                                                       "e": [1.0, None], "f": [True]}


def test_plot_range_comes_from_the_estimate_and_its_band() -> None:
    v = np.concatenate([np.full(5, -350.0), np.full(995, 28.0)])  # a start transient of 5 samples
    s = np.full(1000, 0.5)
    lo, hi = band_limits(v, s)  # type: ignore[misc]
    assert 25.0 < lo < 27.0 and 29.0 < hi < 31.0
    assert band_limits(np.full(3, np.nan), s[:3]) is None


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("defects") / "drop"
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=8.0, imu_rate_hz=100.0, baro_rate_hz=50.0, truth_rate_hz=50.0,
                                 seed=4))
    return path


def test_baro_only_reports_the_fused_sensor_only_and_json_is_strict(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--mode", "baro_only",
                 "--out", str(out), "--no-mcap", "--no-plots"]) == 0

    def refuse(name: str) -> None:
        raise AssertionError(f"bare {name} in summary.json")

    s = json.loads((out / "summary.json").read_text(), parse_constant=refuse)
    assert set(s["samples"]) == set(s["rejected"]) == set(s["nis_in_band_fraction"]) == {"baro"}


def test_command_line_times_are_the_logs_own_clock(bag: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """make-bag's clock is the simulation time: --start 2 --end 6 keeps those samples, the CSV's
    t is on the same clock, and --switch-system / --window take it too."""
    out = tmp_path / "out"
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--start", "2", "--end", "6",
                 "--switch-system", "4:cruciform_4to1", "--out", str(out), "--no-mcap", "--no-plots"]) == 0
    t = read_csv(out / "estimates.csv")["t"]
    assert 2.0 <= t[0] < 2.05 and 5.95 < t[-1] <= 6.0
    s = json.loads((out / "summary.json").read_text())
    assert s["reset_reasons"] == {}  # the switch is a fresh filter, not a reset
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--start", "100",
                 "--out", str(tmp_path / "none"), "--no-mcap", "--no-plots"]) != 0
    assert "(log clock); the log runs 2.3" in capsys.readouterr().err
