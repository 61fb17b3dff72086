"""The still (not yet released) state, flight phases and a far pad segment (issue 18)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.bag.csv_import import import_csv
from parachute_ros.bag.reader import log_epoch_s, read_samples, read_series, read_states, read_truth
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.cli.main import main
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.config import CALM_AIR
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.evaluation.phases import detect_phases
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

PROMETHEUS = Path(__file__).resolve().parents[1] / "bags" / "prometheus_telemetrum"
CFG = EstimatorConfig.defaults()


@pytest.fixture(scope="module")
def still_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """30 s hanging still at 1000 m, then 15 s of descent (make-bag --still 30)."""
    path = tmp_path_factory.mktemp("still") / "bag"
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=15.0, still_s=30.0, imu_rate_hz=100.0, baro_rate_hz=50.0,
                                 truth_rate_hz=50.0, seed=3))
    return path


def test_a_still_store_is_reported_still_then_released(still_bag: Path) -> None:
    """The issue's defect (a still store taken for a 5.46 m/s descent, 14 resets in 75 s) and its
    fix: mode still with zero velocity, no reset, the descent filter from the release on."""
    series = read_series(still_bag)
    system = load_system("cruciform_4to1")
    res = run_offline(series, system, CFG)
    t = res.t - log_epoch_s(still_bag)
    held = (t > -27.0) & (t < -1.0)  # after the monitor's 2 s window, before the release
    assert res.health["resets"] == 0 and res.health["still_entries"] == 1
    assert np.max(np.abs(res.columns["descent_rate"][held])) < 1e-9
    assert np.all(res.columns["descent_rate_std"][held] < 0.1)
    assert res.health["sensors"]["baro"]["rejected"]["still"] > 1200
    late = t > 3.0
    tr = read_truth(still_bag)
    assert tr is not None
    err = res.columns["descent_rate"][late] - np.interp(res.t[late], tr["t"], tr["descent_rate"])
    assert float(np.sqrt(np.mean(err**2))) < 0.3
    # the defect as the issue measured it, without the vertical-wind state (CALM_AIR); with it the
    # filter takes the still store for one in rising air (1 reset, a 0.26 m/s median descent)
    off = run_offline(series, system, CFG.with_updates({**CALM_AIR, "still.enabled": False}))
    t_off = off.t - log_epoch_s(still_bag)
    assert off.health["resets"] >= 3  # the defect: a descent filter on a still store
    assert np.median(off.columns["descent_rate"][(t_off > -27.0) & (t_off < -1.0)]) > 3.0


def test_the_live_path_holds_still_the_same(still_bag: Path) -> None:
    est = DescentEstimator(load_system("cruciform_4to1"), CFG)
    sources = []
    for s in read_samples(still_bag):
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if e is not None:
            sources.append(e.source)
    h = est.health()
    offline = run_offline(read_series(still_bag), load_system("cruciform_4to1"), CFG).health
    assert h["resets"] == 0 and h["still_entries"] == 1 and h["mode"] == "descent"
    assert h["sensors"]["baro"]["rejected"] == offline["sensors"]["baro"]["rejected"]
    assert sources.count("still") > 2500


def test_prometheus_phases_from_the_logger_state_and_the_barometer() -> None:
    series = read_series(PROMETHEUS, missing="skip")
    epoch = log_epoch_s(PROMETHEUS)
    b = series.baro
    f = detect_phases(b.t - epoch, b.pressure_pa, states=[(t - epoch, n) for t, n in read_states(PROMETHEUS)])
    assert f.events["apogee"] == pytest.approx(29.93, abs=0.01)  # AltOS 'drogue'
    assert f.events["main_deployment"] == pytest.approx(157.97, abs=0.01)  # AltOS 'main'
    assert f.events["landing"] == pytest.approx(223.0, abs=1.0)  # SOURCE: touchdown at about 223 s
    steady = {p.name: p.steady for p in f.steady()}
    assert 30.0 < steady["drogue"][0] < 50.0 and 155.0 < steady["drogue"][1] < 157.97
    assert 158.5 < steady["main"][0] < 165.0 and 220.0 < steady["main"][1] < 223.0
    # without the logger's states: the barometer alone finds the main deployment
    g = detect_phases(b.t - epoch, b.pressure_pa)
    assert g.events["main_deployment"] == pytest.approx(157.97, abs=2.0)


def test_a_far_pad_segment_then_a_long_gap(tmp_path: Path) -> None:
    """5 s on the pad 1000 s before a drop (the FIRM logs' old chunk): the pad is a far segment,
    the drop is estimated from its start, no reset; the whole log as one run: the still state
    holds the pad (without it: a time_gap reset)."""
    drop = make_drop("cruciform_4to1", duration_s=12.0, seed=9)
    imu = [s for s in drop.samples if isinstance(s, ImuSample)]
    baro = [s for s in drop.samples if isinstance(s, BaroSample)]
    t = np.array([s.t for s in imu])
    p = np.interp(t, [s.t for s in baro], [s.pressure_pa for s in baro])
    rows = [(s.t + 2000.0, *s.accel, *s.gyro, pk) for s, pk in zip(imu, p, strict=True)]
    rng = np.random.default_rng(0)
    pad_p = float(atmosphere.pressure(0.0))
    pad = [(1000.0 + 0.01 * k, *(rng.normal(0, 0.02, 2)), 9.80665 + rng.normal(0, 0.02),
            *rng.normal(0, 0.002, 3), pad_p + rng.normal(0, 1.0)) for k in range(500)]
    csv = tmp_path / "log.csv"
    with csv.open("w") as fh:
        fh.write("t,ax,ay,az,gx,gy,gz,p\n")
        for r in pad + rows:
            fh.write(",".join(f"{v:.9f}" for v in r) + "\n")
    mapping = {"time": {"column": "t", "unit": "s"},
               "imu": {"accel": {"unit": "m/s^2", "x": "ax", "y": "ay", "z": "az"},
                       "gyro": {"unit": "rad/s", "x": "gx", "y": "gy", "z": "gz"}},
               "baro": {"column": "p", "unit": "Pa"}}
    bag = tmp_path / "bag"
    import_csv(csv, mapping, bag)
    out = tmp_path / "out"
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--out", str(out), "--no-mcap",
                 "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    names = [ph["name"] for ph in s["flight"]["phases"]]
    assert names[0] == "far_segment" and "descent" in names
    assert s["resets"] == 0 and s["phases"]["descent"]["resets"] == 0
    assert s["phases"]["descent"]["steady_s"][0] == pytest.approx(2000.0, abs=0.05)
    assert s["phases"]["descent"]["median_abs_error_mps"] < 0.3
    # the whole log through one filter: the still state holds the pad, no reset either ...
    whole = tmp_path / "whole"
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--phases", "off", "--out", str(whole),
                 "--no-mcap", "--no-plots"]) == 0
    assert json.loads((whole / "summary.json").read_text())["resets"] == 0
    # ... which without it took the pad for a descent and reset at the gap
    assert main(["estimate", str(bag), "--system", "cruciform_4to1", "--phases", "off", "--param",
                 "still.enabled=false", "--out", str(whole), "--force", "--no-mcap", "--no-plots"]) == 0
    assert json.loads((whole / "summary.json").read_text())["reset_reasons"].get("time_gap", 0) >= 1


def test_the_descent_filter_starts_with_the_gyro_bias_of_the_still_stretch(still_bag: Path) -> None:
    """Calibrated from the still state: at the release the filter's gyro bias is the still
    stretch's mean pitch rate (truth within 3 sigma), the same offline and live."""
    system = load_system("cruciform_4to1")
    est = DescentEstimator(system, CFG)
    first = None
    for s in read_samples(still_bag):
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if e is not None and e.source == "init" and est.health()["still_entries"] == 1:
            first = (e.t, float(est.x[est.layout.index("gyro_bias")]),
                     float(np.sqrt(est.P[est.layout.index("gyro_bias"), est.layout.index("gyro_bias")])))
            break
    assert first is not None
    t_init, bias, std = first
    tr = read_truth(still_bag)
    assert tr is not None
    r_bs = sensor_from_body(system).T
    still_t = (tr["t"] - log_epoch_s(still_bag) > -27.0) & (tr["t"] - log_epoch_s(still_bag) < -0.5)
    truth = float((r_bs @ np.column_stack([tr[f"imu_gyro_bias_{a}"] for a in "xyz"])[still_t].mean(axis=0))[1])
    assert abs(bias - truth) < 3.0 * std and std < 1e-4  # initial.gyro_bias_std is 0.01 rad/s
    res = run_offline(read_series(still_bag), system, CFG)
    k = int(np.flatnonzero(np.isclose(res.t, t_init, atol=1e-9, rtol=0.0))[0])
    assert res.columns["gyro_bias"][k] == pytest.approx(bias, abs=1e-12)
