"""Identification (issue 19): parameters -> system, Fisher identifiability, recovery, outputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from parachute_ros.bag.reader import read_series
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import load_estimator_config
from parachute_ros.core.identification.fisher import analyze_information
from parachute_ros.core.identification.parameters import nominal_values, parse_parameters, system_with
from parachute_ros.core.identification.run import check_series, identify
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.sensors.series import BAROMETER
from parachute_ros.core.stability.margins import analyze

TRUTH = {"k33": 2.3, "tau": 0.2}


@pytest.fixture(scope="module")
def oscillating_bag(tmp_path_factory: pytest.TempPathFactory):
    truth = system_with(load_system("cruciform_4to1"), TRUTH)
    path = tmp_path_factory.mktemp("ident") / "osc.mcap"
    return make_drop_bag(truth, load_sensor_profile("consumer"), path,
                         DropBagOptions(duration_s=15.0, seed=3)).path


@pytest.fixture(scope="module")
def steady_bag(tmp_path_factory: pytest.TempPathFactory):
    """Released upright at the steady speed: no pitch oscillation at all."""
    path = tmp_path_factory.mktemp("ident") / "steady.mcap"
    return make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), path,
                         DropBagOptions(duration_s=10.0, seed=2, initial_pitch_deg=0.0)).path


def test_system_with_sets_every_parameter_and_keeps_the_rest():
    base = load_system("ringslot")
    values = {"cn_alpha": 0.7, "ct0": 0.55, "k11": 1.1, "k33": 2.4, "tau": 0.3, "z_c": 0.2}
    got = nominal_values(system_with(base, values))
    for k, v in values.items():
        assert got[k] == pytest.approx(v, rel=1e-9), k
    s = system_with(base, {"k33": 2.4})
    assert s.mass_kg == base.mass_kg and nominal_values(s)["cn_alpha"] == nominal_values(base)["cn_alpha"]
    assert system_with(base, {"tau": 0.01}).time_lag_s == 0.0  # below MIN_TAU_S: no lag


def test_unknown_and_repeated_parameter_names_are_refused():
    with pytest.raises(ConfigError, match=r"unknown parameter 'cd0'"):
        parse_parameters("cn_alpha,cd0")
    with pytest.raises(ConfigError, match="named twice"):
        parse_parameters("k33,k33")
    assert parse_parameters(" ct0 , tau ") == ("ct0", "tau")


def test_fisher_statement_nil_and_collinear_information():
    # parameter b carries no information, c and d enter only through their sum
    F = np.array([[4.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1.0, 1.0], [0, 0, 1.0, 1.0]]) * 1e6
    vals = {"cn_alpha": 1.0, "ct0": 0.6, "k11": 1.3, "k33": 2.0}
    r = analyze_information(("cn_alpha", "ct0", "k11", "k33"), F, vals)
    assert r.identifiable == {"cn_alpha": True, "ct0": False, "k11": False, "k33": False}
    assert r.rank == 2
    assert r.std["cn_alpha"] == pytest.approx(1.0 * 1.0 / math.sqrt(4e6))  # ln coordinate: rel. std
    assert math.isnan(r.std["ct0"]) and "no information" in r.reasons["ct0"]
    assert "rank 2 of 4" in r.reasons["k11"]


def test_bag_without_imu_refuses_pitch_parameters(oscillating_bag):
    s = read_series(oscillating_bag, missing="skip")
    baro_only = s.select(s.kind == BAROMETER)
    with pytest.raises(ConfigError, match=r"no IMU samples, but cn_alpha, tau"):
        check_series([baro_only], ("cn_alpha", "ct0", "tau"))
    check_series([baro_only], ("ct0",))  # the drag alone needs only the barometer


def test_no_oscillation_cn_alpha_and_tau_not_identifiable(steady_bag):
    s = read_series(steady_bag, missing="skip")
    ident = identify([s], load_system("cruciform_4to1"), load_estimator_config(None),
                     names=("cn_alpha", "ct0", "tau"), slice_points=0)
    fi = ident.fit.fisher
    assert fi.identifiable["cn_alpha"] is False and fi.identifiable["tau"] is False
    assert fi.identifiable["ct0"] is True
    assert abs(ident.fit.values["ct0"] / 0.65 - 1.0) < 0.03
    # the identified system keeps the nominal values of what the bag cannot identify
    assert ident.values["tau"] == 0.0 and ident.values["cn_alpha"] == nominal_values(
        load_system("cruciform_4to1"))["cn_alpha"]


def test_recovery_on_a_short_oscillating_bag(oscillating_bag):
    s = read_series(oscillating_bag, missing="skip")
    nominal = load_system("cruciform_4to1")
    ident = identify([s], nominal, load_estimator_config(None), slice_points=0)
    v, fi = ident.fit.values, ident.fit.fisher
    truth = nominal_values(system_with(nominal, TRUTH))
    assert all(fi.identifiable.values())
    assert abs(v["cn_alpha"] / truth["cn_alpha"] - 1) < 0.10
    assert abs(v["ct0"] / truth["ct0"] - 1) < 0.03
    assert abs(v["k33"] / truth["k33"] - 1) < 0.15
    assert abs(v["tau"] - truth["tau"]) < 0.05
    assert ident.fit.nis_sum / ident.fit.dimensions < 2.0  # the fit explains the data


def test_cli_outputs_load_and_follow_the_schema(oscillating_bag, tmp_path, capsys):
    from parachute_ros.cli.main import main
    from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

    out = tmp_path / "ident"
    rc = main(["identify", str(oscillating_bag), "--system", "cruciform_4to1", "--out", str(out),
               "--params", "cn_alpha,ct0,k33,tau", "--margin-samples", "4"])
    assert rc == 0
    doc = json.loads((out / "identification.json").read_text())
    assert set(doc) >= {"parameters", "correlation", "log_likelihood", "samples"}
    assert set(doc["parameters"]) == {"cn_alpha", "ct0", "k33", "tau"}
    for p in doc["parameters"].values():
        assert set(p) >= {"value", "std", "identifiable"}
        assert p["identifiable"] is True and p["std"] > 0.0
    assert doc["correlation"]["k33"]["k33"] == pytest.approx(1.0)
    assert doc["log_likelihood"] < 0.0 and doc["samples"]["gyro"] > 0
    assert doc["margins"]["damping_ratio"]["std_linearized"] > 0.0
    system = load_system(out / "identified.yaml")
    assert nominal_values(system)["k33"] == pytest.approx(doc["parameters"]["k33"]["value"])
    assert analyze(system, altitude_m=900.0).stable
    assert simulate(system, SimulationOptions(duration_s=2.0)).t[-1] == pytest.approx(2.0)
    for png in ("estimates.png", "likelihood_profiles.png", "residuals.png", "pitch.png"):
        assert (out / png).stat().st_size > 1000
    assert "| k33 (-) |" in (out / "report.md").read_text()
    # refuses to overwrite, and names an unknown parameter
    assert main(["identify", str(oscillating_bag), "--system", "cruciform_4to1", "--out", str(out)]) != 0
    assert main(["identify", str(oscillating_bag), "--out", str(tmp_path / "x"), "--params", "cd"]) != 0
    err = capsys.readouterr().err
    assert "already exists" in err and "unknown parameter 'cd'" in err


def test_criterion_is_first_order_in_tau_below_the_smallest_modelled_lag(steady_bag):
    from parachute_ros.core.identification.likelihood import Criterion, decimate, identification_config
    from parachute_ros.core.identification.parameters import MIN_TAU_S

    s = decimate(read_series(steady_bag, missing="skip"), 16)
    crit = Criterion(load_system("cruciform_4to1"), identification_config(
        load_estimator_config(None), decimation=16, baro=2), [s], ("ct0", "tau"))
    e0, _, _ = crit.residuals({"tau": 0.0})
    e1, _, _ = crit.residuals({"tau": MIN_TAU_S})
    eh, _, _ = crit.residuals({"tau": 0.25 * MIN_TAU_S})
    np.testing.assert_allclose(eh, 0.75 * e0 + 0.25 * e1, rtol=1e-12)
    assert not np.allclose(e0, e1)  # the lag changes the innovations


def test_cli_refuses_phase_and_an_empty_window(oscillating_bag, tmp_path, capsys):
    from parachute_ros.cli.main import main

    assert main(["identify", str(oscillating_bag), "--system", "cruciform_4to1", "--out",
                 str(tmp_path / "a"), "--phase", "main"]) == 1
    assert main(["identify", str(oscillating_bag), "--system", "cruciform_4to1", "--out",
                 str(tmp_path / "b"), "--start", "5", "--end", "2"]) == 1
    assert main(["identify", str(oscillating_bag), "--system", "cruciform_4to1", "--out",
                 str(tmp_path / "c"), "--start", "100"]) == 1
    err = capsys.readouterr().err
    assert (f"--phase 'main': bag {str(oscillating_bag)!r} has no steady phase of that name; phases found: "
            "none (no apogee, deployment or landing found") in err
    assert "--end 2.0 must be after --start 5.0" in err
    assert "no /imu/data or /baro samples in the selected window" in err


def _baro_only_series(pressure: np.ndarray, rate_hz: float):
    from parachute_ros.core.sensors.series import BaroColumns, ImuColumns, SampleSeries

    t = np.arange(pressure.size) / rate_hz
    imu = ImuColumns(t=np.zeros(0), accel=np.zeros((0, 3)), gyro=np.zeros((0, 3)), accel_cov=np.zeros((0, 9)),
                     gyro_cov=np.zeros((0, 9)), orientation=np.zeros((0, 4)), orientation_cov=np.zeros((0, 9)))
    return SampleSeries.in_stamp_order(imu, BaroColumns(t, pressure, np.zeros(pressure.size)))


def test_block_noise_of_the_barometer_white_keeps_nominal_coloured_is_measured():
    from parachute_ros.core.identification.likelihood import baro_block_std

    rng = np.random.default_rng(7)
    n, rate, k = 4000, 91.0, 16  # 44 s at the FIRM boards' rate, blocks of 16
    ramp = 101325.0 - 290.0 * np.arange(n) / rate  # a 25 m/s descent: ~290 Pa/s
    white = ramp + rng.normal(0.0, 6.0, n)
    # white noise: kept at its nominal block std 6 / sqrt(16) (the data do not reject it)
    assert baro_block_std(_baro_only_series(white, rate), k, 1.5) == 1.5
    # plus a static-port error, Gauss-Markov sigma 100 Pa, tau 0.5 s: the mean of 16 samples
    # (0.18 s) keeps most of it; measured, it matches the expectation of the process within 15 %
    phi = math.exp(-1.0 / (rate * 0.5))
    gm = np.zeros(n)
    for i in range(1, n):
        gm[i] = phi * gm[i - 1] + math.sqrt(1.0 - phi * phi) * 100.0 * rng.normal()
    got = baro_block_std(_baro_only_series(white + gm, rate), k, 1.5)
    # expectation: block-mean covariances C(j) of c(m) = 100^2 phi^|m| + 6^2 [m = 0];
    # Var(y[i+2] - 2 y[i+1] + y[i]) / 6 = (6 C0 - 8 C1 + 2 C2) / 6
    a, b = np.meshgrid(np.arange(k), np.arange(k))
    C = [float(np.mean(1e4 * phi ** np.abs(j * k + b - a) + 36.0 * (j * k + b - a == 0))) for j in range(3)]
    expected = math.sqrt((6 * C[0] - 8 * C[1] + 2 * C[2]) / 6.0)
    assert got == pytest.approx(expected, rel=0.15)
    assert got > 10.0 * 1.5  # against 1.5 Pa if the block mean divided white noise
