"""Acceptance of the descent UKF (issue 5) on seeded synthetic drops and the Prometheus log.

Truth: variable apparent mass (illustrative table); filter: the presets' constant coefficients
(paper, k11 = 1.3, k33 = 2.0) as the starting point of its apparent-mass states. Consumer sensor
profile (ICM-42688-P + MS5611: biases, scale factors, noise, quantisation, jitter, baro lag),
IMU 100 Hz, baro 50 Hz, 25 s from 1000 m at 10 deg, sensor seeds 1-5 (seed 2 is the seed of the
committed cruciform bag; known shortfalls are strict xfails). Statistics after 5 s. Also: 400 Hz
over 60 s (the make-bag rate), and filters started mid-descent.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estimator_data import Drop, full_states, make_drop

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.config import CALM_AIR
from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.evaluation.consistency import conditional_on_draws, fraction_in_band, nees
from parachute_ros.core.evaluation.offline import OfflineResult, run_offline, summarize
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import ImuSample

PROMETHEUS = Path(__file__).resolve().parents[1] / "bags" / "prometheus_telemetrum"
CFG = EstimatorConfig.defaults().with_updates(CALM_AIR)  # the drops are calm air; the Prometheus log: defaults


# seeds 1 and 2 are the acceptance seeds; 3-5 keep the known shortfalls visible
CASES = [(preset, seed) for preset in ("hemispherical", "cruciform_4to1") for seed in (1, 2, 3, 4, 5)]
# Known shortfalls, kept visible (strict: they fail the suite the day they start passing);
# analysis in msg_docs/estimator.md, "Consistency".
NEES_XFAIL: dict[tuple[str, int], str] = {
    # the consider gyro scale (model.consider_gyro_scale, std gyro.scale_error_std = 0.5 %, the
    # data sheet's) carries the scale factor the ensemble of gyros may have; these two drew
    # +0.12 % and -0.05 %, so their q errors are a quarter of the std it gives (q nse 0.13-0.14,
    # theta 0.16-0.27): cautious. Without the consider state the large draws (seeds 5, 11, 12:
    # -0.68 %, -1.12 %, -1.14 %) are overconfident instead (NEES in band 0.67, 0.10, 0.10).
    # (given the drawn scale both are in band: test_the_nees_shortfalls_are_the_draw_of_the_gyro_scale)
    ("hemispherical", 1): "consider gyro scale 0.5 % against a drawn +0.12 %: cautious (0.618 in band)",
    ("hemispherical", 3): "consider gyro scale 0.5 % against a drawn -0.05 %: cautious (0.689 in band)",
}
BASELINE_XFAIL: dict[tuple[str, int], str] = {}


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, int], tuple[Drop, OfflineResult, dict[str, Any]]]:
    out = {}
    for preset, seed in CASES:
        drop = make_drop(preset, duration_s=25.0, seed=seed)
        res = run_offline(drop.samples, drop.filter_system, CFG)
        out[preset, seed] = (drop, res, summarize(res, drop.truth, convergence_time_s=5.0))
    return out


def _case(case: tuple[str, int], xfails: dict[tuple[str, int], str]) -> Any:
    if case in xfails:
        return pytest.param(case, marks=pytest.mark.xfail(reason=xfails[case], strict=True))
    return case


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_rms_errors_after_five_seconds(runs: dict[Any, Any], case: tuple[str, int]) -> None:
    drop, _, s = runs[case]
    rms = s["rms"]
    assert rms["pitch_deg"] <= 2.0
    assert rms["alpha_deg"] <= 3.0
    assert rms["descent_rate_mps"] <= 0.3
    assert rms["lateral_velocity_mps"] <= 0.5
    assert s["resets"] == 0 and s["estimates"] >= len(drop.samples) - 2  # one per sample


@pytest.mark.slow
@pytest.mark.parametrize("case", [_case(c, NEES_XFAIL) for c in CASES])
def test_nees_inside_the_95_percent_band_for_80_percent_of_samples(runs: dict[Any, Any],
                                                                  case: tuple[str, int]) -> None:
    _, _, s = runs[case]
    assert s["nis_in_band_fraction"]["baro"] >= 0.8  # the barometer innovations are consistent
    assert s["nees_in_band_fraction"] >= 0.8


KIN4 = ("theta", "u", "w", "q")
DRAWS = ("gyro_scale", "baro_bias", "accel_bias_x")  # per-run constants no measurement separates


@functools.cache
def _full_states(case: tuple[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Stamps, full states and covariances (all 16 states) of a case's run, per sample."""
    drop = make_drop(case[0], duration_s=25.0, seed=case[1])
    return full_states(drop.samples, drop.filter_system, CFG)


def _nees_given(runs: dict[Any, Any], case: tuple[str, int], given: tuple[str, ...]
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample NEES over (theta, u, w, q) after 5 s: plain, and conditioned on the true
    values of the states ``given`` (the sensor model's draws of this run)."""
    drop = runs[case][0]
    t, x, P, names = _full_states(case)
    assert drop.accel_bias_x_path is not None
    truth = {"gyro_scale": np.full(t.shape, drop.gyro_scale_pitch),
             "baro_bias": np.full(t.shape, drop.baro_offset_pa),
             "accel_bias_x": np.interp(t, drop.truth["t"], drop.accel_bias_x_path)}  # with its walk
    sel = t >= t[0] + 5.0
    k = [names.index(n) for n in KIN4]
    m = [names.index(n) for n in given]
    err = np.stack([x[:, j] - np.interp(t, drop.truth["t"], drop.truth[n])
                    for j, n in zip(k, KIN4, strict=True)], 1)[sel]
    cov = P[sel][:, k][:, :, k]
    dc = np.stack([truth[n] for n in given], axis=1)[sel] - x[sel][:, m]
    e_c, c_c = conditional_on_draws(err, cov, P[sel][:, k][:, :, m], P[sel][:, m][:, :, m], dc)
    return nees(err, cov), nees(e_c, c_c)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(NEES_XFAIL))
def test_the_nees_shortfalls_are_the_draw_of_the_gyro_scale(runs: dict[Any, Any],
                                                            case: tuple[str, int]) -> None:
    """The strict xfails above are cautious because of one unobservable constant per run (the gyro
    scale, a consider state): conditioned on the drawn value the same run is in band."""
    drop, _, s = runs[case]
    plain, given = _nees_given(runs, case, ("gyro_scale",))
    lo, _ = chi2_band(4)
    assert fraction_in_band(plain, 4) == pytest.approx(s["nees_in_band_fraction"], abs=0.01)
    assert fraction_in_band(plain, 4) < 0.8 and np.mean(plain < lo) > 0.2  # cautious, not overconfident
    assert abs(drop.gyro_scale_pitch) < 0.3 * CFG.gyro.scale_error_std  # a small draw
    assert fraction_in_band(given, 4) >= 0.8


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_given_the_runs_sensor_draws_every_drop_is_consistent(runs: dict[Any, Any],
                                                               case: tuple[str, int]) -> None:
    """Conditioned on the run's draws of the gyro scale, barometer offset and accelerometer x
    bias path (constants that no measurement of one run separates, the bias with its random
    walk), the acceptance drops have their NEES in band for >= 80 % of the samples, with a mean
    NEES between 1.2 and 8 (4 expected)."""
    _, given = _nees_given(runs, case, DRAWS)
    assert fraction_in_band(given, 4) >= 0.8
    assert 1.2 < float(np.mean(given)) < 8.0


@pytest.mark.slow
@pytest.mark.parametrize("case", [_case(c, BASELINE_XFAIL) for c in CASES])
def test_model_based_filter_beats_the_model_free_baseline_by_two(runs: dict[Any, Any],
                                                                 case: tuple[str, int]) -> None:
    _, _, s = runs[case]
    base = s["baseline"]["rms"]
    assert base["descent_rate_mps"] >= 2.0 * s["rms"]["descent_rate_mps"]
    assert base["pitch_deg"] >= 2.0 * s["rms"]["pitch_deg"]


@pytest.mark.slow
def test_reference_filterpy_path_gives_the_same_estimates() -> None:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    outs = {}
    for backend in ("compiled", "reference"):
        est = DescentEstimator(drop.filter_system, CFG, backend=backend)
        outs[backend] = [est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
                         for s in drop.samples]
        outs[backend + "_x"] = est.x
    comp, ref = outs["compiled"], outs["reference"]
    assert len(comp) == len(ref) > 100
    worst = 0.0
    for a, b in zip(comp, ref, strict=True):
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            ra, rb = a.row(), b.row()
            worst = max([worst, *(abs(ra[k] - rb[k]) for k in ra)])
            assert a.nis.keys() == b.nis.keys()
            worst = max([worst, *(abs(a.nis[k] - b.nis[k]) for k in a.nis)])
    assert worst < 1e-6
    assert np.allclose(outs["compiled_x"], outs["reference_x"], rtol=1e-9, atol=1e-6)


def _prometheus(samples: list[Any], reference: dict[str, np.ndarray], name: str, a: float,
                b: float, w0: float, w1: float, t0: float) -> dict[str, float]:
    cfg = EstimatorConfig.defaults().with_updates({  # a real descent: the defaults (vertical wind on)
        "mode": "baro_only", "baro.noise_std": 30.0, "model.max_step_s": 0.05,
        "initial.drag_scale_std": 0.3, "process_noise.drag_scale": 0.01})
    est = DescentEstimator(load_system(name), cfg)
    out = [est.process_baro(s) for s in samples if a <= s.t - t0 <= b]
    est_list = [e for e in out if e is not None]
    t = np.array([e.t for e in est_list]) - t0
    rate = np.array([e.descent_rate for e in est_list])
    ref = np.interp(t, reference["t"] - t0, reference["descent_rate"])
    sel = (t >= w0) & (t <= w1)
    return {"median_diff": float(np.median(rate[sel] - ref[sel])),
            "median_abs_diff": float(np.median(np.abs(rate[sel] - ref[sel]))),
            "median_estimate": float(np.median(rate[sel])),
            "median_reference": float(np.median(ref[sel])), "resets": est.health()["resets"]}


@pytest.mark.slow
def test_baro_only_prometheus_descent_rate_matches_the_loggers_speed() -> None:
    """Baro-only filter, drogue system on the drogue descent, main system after the main opens
    (AltOS times: drogue 29.93 s, main 157.97 s; steady windows from SOURCE.md)."""
    from parachute_ros.bag.reader import read_reference, read_samples

    samples = read_samples(PROMETHEUS, imu_topic=None)
    reference = read_reference(PROMETHEUS)
    assert reference is not None
    t0 = samples[0].t + 0.30  # the log starts at AltOS time -0.30 s
    drogue = _prometheus(samples, reference, "prometheus_drogue", 32.0, 157.5, 50.0, 90.0, t0)
    main = _prometheus(samples, reference, "prometheus_main", 159.5, 222.0, 163.0, 183.0, t0)
    for phase, expected in ((drogue, 28.7), (main, 6.5)):
        assert abs(phase["median_diff"]) <= 1.0
        assert abs(phase["median_estimate"] - phase["median_reference"]) <= 1.0
        assert phase["median_estimate"] == pytest.approx(expected, abs=1.0)
        assert phase["resets"] == 0
    assert main["median_abs_diff"] <= 1.0
    # under the drogue the logger's own speed (which also uses its accelerometer) fluctuates by
    # about 2 m/s rms around its trend; barometric pressure alone (about 20-30 Pa of noise at
    # 10 Hz) cannot follow those fluctuations, see msg_docs/estimator.md
    assert drogue["median_abs_diff"] <= 1.6
    assert math.isfinite(drogue["median_abs_diff"])


# the defaults until session 5: fixed budget, velocity taken for vertical, white gyro scale error
FIXED = CFG.with_updates({"disturbance.budget": "fixed", "disturbance.u_std": 0.15,
                          "disturbance.w_std": 0.05, "disturbance.q_std": 0.05,
                          "initial.flight_path_std_deg": 0.0, "model.consider_gyro_scale": False})


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 4])
def test_the_motion_budget_makes_the_cruciform_consistent_where_a_fixed_one_is_cautious(
        runs: dict[Any, Any], seed: int) -> None:
    """The model error scales with the motion the canopy sustains: sized from the filter model's
    own descent, the cruciform's budget falls to the floors and NEES is in band; a fixed budget
    sized for the hemispherical (the defaults until session 5) leaves it cautious."""
    drop, _, s = runs["cruciform_4to1", seed]  # the defaults, as in the acceptance cases
    fixed = summarize(run_offline(drop.samples, drop.filter_system, FIXED), drop.truth, convergence_time_s=5.0)
    assert fixed["nees_in_band_fraction"] < 0.8 <= s["nees_in_band_fraction"]
    assert s["rms"]["pitch_deg"] < 0.5 * fixed["rms"]["pitch_deg"]  # and more accurate


HZ400 = [("hemispherical", 1),
         pytest.param(("cruciform_4to1", 1), marks=pytest.mark.xfail(
             strict=True, reason="400 Hz, 60 s: cautious (0.78 in band; 0.756 with the session-5 "
             "floors; q_std 0.0005 would give 0.81 but an overconfident imu_only descent rate)"))]


@pytest.mark.slow
@pytest.mark.parametrize("case", HZ400)
def test_at_the_make_bag_rate_of_400_hz_over_60_s(case: tuple[str, int]) -> None:
    """The make-bag defaults (IMU 400 Hz) and the committed bags' length: more samples per
    correlation time of the model error than at 100 Hz."""
    preset, seed = case
    drop = make_drop(preset, duration_s=60.0, imu_rate_hz=400.0, seed=seed)
    s = summarize(run_offline(drop.samples, drop.filter_system, CFG), drop.truth, convergence_time_s=5.0)
    assert s["rms"]["pitch_deg"] <= 2.0 and s["rms"]["descent_rate_mps"] <= 0.3
    assert s["nees_in_band_fraction"] >= 0.8


# (preset, start after release s): a swinging hemispherical, a cruciform still settling
MID = [("hemispherical", 10.0), ("cruciform_4to1", 2.0)]


@functools.cache  # seed 1 serves both tests below
def _mid(preset: str, start: float, seed: int) -> dict[str, Any]:
    drop = make_drop(preset, duration_s=start + 25.0, seed=seed)
    samples = [s for s in drop.samples if s.t >= start - 0.005]
    return summarize(run_offline(samples, drop.filter_system, CFG), drop.truth, convergence_time_s=5.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", MID)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_filter_started_mid_descent_meets_the_rms_bounds(case: tuple[str, float], seed: int) -> None:
    """A bag that begins after the release, or a reset in the live node, starts the filter in a
    swinging descent, where the velocity is not vertical (gamma up to 19 deg for the
    hemispherical): initial.flight_path_std_deg covers that. With the velocity taken for vertical
    the hemispherical from 10 s had pitch RMS 2.0-2.1 deg, NEES in band 0.00."""
    s = _mid(*case, seed)
    assert s["rms"]["pitch_deg"] <= 2.0 and s["rms"]["alpha_deg"] <= 3.0
    assert s["rms"]["descent_rate_mps"] <= 0.3 and s["rms"]["lateral_velocity_mps"] <= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("case", MID)
def test_a_filter_started_mid_descent_is_consistent(case: tuple[str, float]) -> None:
    s = _mid(*case, 1)
    assert s["nees_in_band_fraction"] >= 0.8
