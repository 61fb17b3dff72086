"""``parachute-ros estimate`` end to end: synthetic bag -> CSV, summary, plots, MCAP; Prometheus."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estimator_data import full_states

from parachute_ros.bag.reader import bag_custom_data, bag_topics, read_samples, read_truth, read_vectors
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.cli.main import main
from parachute_ros.core.estimation import FIELDS, EstimatorConfig
from parachute_ros.core.evaluation.consistency import conditional_on_draws, fraction_in_band, nees
from parachute_ros.core.evaluation.draws import accel_bias_x_path, draw_states
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.simulation.io import read_csv

PROMETHEUS = Path(__file__).resolve().parents[1] / "bags" / "prometheus_telemetrum"


@pytest.fixture(scope="module")
def estimated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("est")
    bag = root / "drop"
    system = load_system("cruciform_4to1", overrides={
        "apparent_mass": {"model": "table", "table": "illustrative_hemispherical"}})
    make_drop_bag(system, load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=8.0, imu_rate_hz=100.0, baro_rate_hz=50.0,
                                 truth_rate_hz=100.0, seed=3))
    out = root / "out"
    code = main(["estimate", str(bag), "--system", "cruciform_4to1", "--out", str(out)])
    return {"bag": bag, "out": out, "code": code,
            "summary": json.loads((out / "summary.json").read_text())}


@pytest.mark.slow
def test_estimate_writes_csv_summary_plots_and_mcap(estimated: dict[str, Any]) -> None:
    out, s = estimated["out"], estimated["summary"]
    assert estimated["code"] == 0
    cols = read_csv(out / "estimates.csv")
    for name in ("t", *FIELDS):
        assert name in cols and (name == "t" or f"{name}_std" in cols)
    assert np.all(np.isfinite(np.column_stack([cols[n] for n in ("t", *FIELDS)])))
    assert set(s["rms"]) >= {"pitch_deg", "alpha_deg", "descent_rate_mps", "lateral_velocity_mps"}
    assert s["convergence_time_s"] == 5.0 and 0.0 <= s["nees_in_band_fraction"] <= 1.0
    for key in ("nis_in_band_fraction", "rejected", "samples"):
        assert set(s[key]) == {"accel", "gyro", "baro", "orientation"}
    assert s["samples"]["accel"] == 801 and s["samples"]["baro"] == 401
    assert s["rms"]["pitch_deg"] < 2.0 and s["rms"]["descent_rate_mps"] < 0.3
    assert s["baseline"]["rms"]["descent_rate_mps"] > 2 * s["rms"]["descent_rate_mps"]
    # one plot per estimate, and the NEES against its band (the bag has truth)
    assert sorted(p.name for p in (out / "plots").glob("*.png")) == sorted(
        [f"{n}.png" for n in FIELDS] + ["consistency.png"])
    topics = bag_topics(out / "estimates")
    inputs = bag_topics(estimated["bag"])
    assert all(topics[t] == inputs[t] for t in inputs)  # every input topic copied
    n = cols["t"].size
    for topic in ("/estimate/pitch", "/estimate/descent_rate", "/estimate/odometry"):
        assert topics[topic][1] == n
    _, pitch = read_vectors(out / "estimates", "/estimate/pitch")  # type: ignore[misc]
    assert np.allclose(pitch[:, 0], cols["theta"], atol=1e-9)
    assert np.allclose(pitch[:, 1], cols["theta_std"], atol=1e-9)


@pytest.mark.slow
def test_csv_equals_the_in_process_offline_run(estimated: dict[str, Any]) -> None:
    samples = read_samples(estimated["bag"])
    res = run_offline(samples, load_system("cruciform_4to1"), EstimatorConfig.defaults())
    cols = read_csv(estimated["out"] / "estimates.csv")
    epoch = int(bag_custom_data(estimated["bag"])["parachute_ros.epoch_ns"]) * 1e-9
    assert np.allclose(cols["t"], res.t - epoch, atol=1e-6)  # the log's clock: simulation time
    for name in FIELDS:
        assert np.allclose(cols[name], res.columns[name], rtol=1e-8, atol=1e-8), name
    truth = read_truth(estimated["bag"])
    assert truth is not None
    err = res.columns["theta"] - np.interp(res.t, truth["t"], truth["theta"], right=np.nan)
    rms = math.degrees(float(np.sqrt(np.nanmean(err[res.t >= res.t[0] + 5.0] ** 2))))
    assert estimated["summary"]["rms"]["pitch_deg"] == pytest.approx(rms, rel=1e-9)


@pytest.mark.slow
def test_summary_conditions_the_nees_on_the_bags_sensor_draws(estimated: dict[str, Any]) -> None:
    """make-bag records its sensor draws (and the accelerometer bias path as truth); the
    summary's NEES given them equals the conditional NEES from a per-sample filter's full P."""
    s, bag = estimated["summary"], estimated["bag"]
    system = load_system("cruciform_4to1")
    truth = read_truth(bag)
    assert truth is not None
    const = draw_states(json.loads(bag_custom_data(bag)["parachute_ros.sensor_draws"]), system)
    path = accel_bias_x_path(truth, system)
    assert path is not None and path[0] == pytest.approx(const["accel_bias_x"], abs=1e-12)
    assert path[-1] != path[0]  # the random walk
    assert s["sensor_draws"]["gyro_scale"] == pytest.approx(const["gyro_scale"], rel=1e-12)
    assert s["sensor_draws"]["baro_bias"] == pytest.approx(const["baro_bias"], rel=1e-12)
    t, x, P, names = full_states(read_samples(bag), system, EstimatorConfig.defaults())
    sel = t >= t[0] + 5.0
    k = [names.index(n) for n in ("theta", "u", "w", "q")]
    m = [names.index(n) for n in ("gyro_scale", "baro_bias", "accel_bias_x")]
    err = np.stack([x[:, i] - np.interp(t, truth["t"], truth[n], right=np.nan)
                    for i, n in zip(k, ("theta", "u", "w", "q"), strict=True)], 1)
    sel &= np.all(np.isfinite(err), axis=1)  # as summarize: no truth after its last stamp
    true_c = np.column_stack([np.full(t.shape, const["gyro_scale"]), np.full(t.shape, const["baro_bias"]),
                              np.interp(t, truth["t"], path)])
    e_c, c_c = conditional_on_draws(err[sel], P[sel][:, k][:, :, k], P[sel][:, k][:, :, m],
                                    P[sel][:, m][:, :, m], true_c[sel] - x[sel][:, m])
    given = nees(e_c, c_c)
    assert s["nees_given_sensor_draws_in_band_fraction"] == pytest.approx(fraction_in_band(given, 4), abs=1e-9)
    plain = nees(err[sel], P[sel][:, k][:, :, k])
    assert fraction_in_band(plain, 4) == pytest.approx(s["nees_in_band_fraction"], abs=1e-9)
    assert abs(np.mean(given) / np.mean(plain) - 1.0) > 0.05  # the draws carry part of the error


@pytest.mark.slow
def test_estimate_refuses_existing_outputs(estimated: dict[str, Any],
                                           capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["estimate", str(estimated["bag"]), "--system", "cruciform_4to1", "--out",
                 str(estimated["out"])])
    assert code == 1
    assert "already exists; pass --force to overwrite it" in capsys.readouterr().err


@pytest.mark.slow
def test_prometheus_baro_only_with_a_canopy_change(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """Times in the log's own clock (AltOS time). The main filter starts after the opening
    shock (AltOS 159.5 s): the opening is not a fully deployed descent. Baro at 10 Hz: RK4
    substeps of 50 ms are enough and 5x cheaper."""
    out = tmp_path / "prom"
    code = main(["estimate", str(PROMETHEUS), "--system", "prometheus_drogue",
                 "--switch-system", "159.5:prometheus_main", "--start", "32", "--end", "222",
                 "--window", "drogue:50:90", "--window", "main:163:183",
                 "--param", "baro.noise_std=30", "--param", "initial.drag_scale_std=0.3",
                 "--param", "process_noise.drag_scale=0.01", "--param", "model.max_step_s=0.05",
                 "--out", str(out), "--no-plots"])
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "baro_only" and "rms" not in s
    assert set(s["samples"]) == set(s["rejected"]) == set(s["nis_in_band_fraction"]) == {"baro"}
    for name, expected in (("drogue", 28.7), ("main", 6.5)):
        w = s["reference"]["windows"][name]
        assert abs(w["median_diff_mps"]) <= 1.0
        assert w["median_estimate_mps"] == pytest.approx(expected, abs=1.0)
        assert w["median_reference_mps"] == pytest.approx(expected, abs=0.5)
    assert "drogue: descent rate median" in capsys.readouterr().out
    assert "/estimate/descent_rate" in bag_topics(out / "estimates")
