"""The 3-D filter on a real FIRM log, phase by phase with the log calibration (estimate3d with a
phases system file), and the pieces it is built from."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.stats import chi2

from parachute_ros.cli.main import main
from parachute_ros.core.estimation3d.offline import Inputs3D
from parachute_ros.core.estimation3d.outputs import descent_rate_std, outputs
from parachute_ros.core.estimation3d.phased import Noise3D, hanging_system, model_error_from_data, phase_inputs
from parachute_ros.core.estimation3d.state import IQ, IV, IWUP, N_E, N_X, grp_to_quat, qmul
from parachute_ros.core.model.kinematics import rpy_matrix
from parachute_ros.core.model.system import load_system

BAGS = Path(__file__).resolve().parents[1] / "bags" / "ncsu_firm"
NOSECONE = BAGS / "government_work_1_nosecone"


@pytest.fixture(scope="module")
def nosecone(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    out = tmp_path_factory.mktemp("nosecone3d")
    assert main(["estimate3d", str(NOSECONE), "--system", "firm_subscale", "--out", str(out)]) == 0
    text = (out / "summary.json").read_text()
    assert "NaN" not in text  # strict JSON
    return json.loads(text), out


def test_a_phases_file_runs_each_steady_phase_with_its_system(nosecone: tuple[dict[str, Any], Path]) -> None:
    summary, _ = nosecone
    phases = summary["phases"]
    assert list(phases) == ["drogue", "main"]
    assert phases["drogue"]["system"] == "firm_subscale_drogue"
    assert phases["main"]["system"] == "firm_subscale_main"
    assert summary["resets"] == 0
    for p in phases.values():
        assert p["resets"] == 0 and p["model_failures"] == 0
        a, b = p["steady_s"]
        assert b - a > 10.0


def test_nosecone_descent_rate_matches_the_barometric_reference(nosecone: tuple[dict[str, Any], Path]) -> None:
    phases = nosecone[0]["phases"]
    for name, level in (("drogue", 17.4), ("main", 5.2)):  # SOURCE.md's window fits
        p = phases[name]
        assert abs(p["median_error_mps"]) < 1.0
        assert p["descent_rate_median_mps"] == pytest.approx(level, abs=1.0)


def test_the_adaptation_brings_the_imu_nis_median_to_the_chi_square_median(
        nosecone: tuple[dict[str, Any], Path]) -> None:
    for p in nosecone[0]["phases"].values():
        assert p["nis_median"]["imu"] == pytest.approx(chi2.median(6), rel=0.1)
        assert 0.25 <= p["adaptive_variance_scale"]["imu_model_error"] <= 100.0
        assert 0.25 <= p["adaptive_variance_scale"]["baro"] <= 100.0
        assert p["nis_in_band_fraction"]["imu"] > 0.6


def test_the_nose_cone_hangs_tip_down_and_the_mounting_follows(nosecone: tuple[dict[str, Any], Path]) -> None:
    summary, _ = nosecone
    pad = rpy_matrix(*np.radians(summary["sensors"]["imu.mounting_rpy_deg"]))[2]
    for p in summary["phases"].values():
        assert p["mounting_from_hanging"] == "aligned"
        z = rpy_matrix(*np.radians(p["mounting_rpy_deg"]))[2]
        assert float(z @ pad) < -0.9  # the other way up from the pad, within 25 deg


def test_estimates_csv_holds_the_steady_windows_in_the_log_clock(nosecone: tuple[dict[str, Any], Path]) -> None:
    summary, out = nosecone
    with (out / "estimates.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t"]) for r in rows])
    sd = np.array([float(r["descent_rate_std_mps"]) for r in rows])
    windows = [p["steady_s"] for p in summary["phases"].values()]
    assert all(any(a - 1e-6 <= x <= b + 1e-6 for a, b in windows) for x in t[:: max(1, t.size // 200)])
    assert np.all(np.isfinite(sd)) and np.all(sd > 0.0)
    assert len(rows) == summary["samples"]["estimates"]


def test_phases_off_refuses_a_phases_file(tmp_path: Path) -> None:
    assert main(["estimate3d", str(NOSECONE), "--system", "firm_subscale", "--out", str(tmp_path),
                 "--phases", "off"]) == 1


def test_descent_rate_std_is_the_first_order_propagation_of_p() -> None:
    rng = np.random.default_rng(4)
    x = np.zeros(N_X)
    q = rng.normal(size=4)
    x[IQ:IQ + 4] = q / np.linalg.norm(q)
    x[IV:IV + 3] = [1.0, -2.0, 20.0]
    x[IWUP] = 0.3
    base = outputs(x[None], 0.0)["descent_rate"][0]
    grad = np.zeros(N_E)
    for i in range(3):
        dp, dq, qn = np.zeros(3), np.empty(4), np.empty(4)
        dp[i] = 1e-6
        grp_to_quat(dp, dq)
        qmul(x[IQ:IQ + 4], dq, qn)
        x2 = x.copy()
        x2[IQ:IQ + 4] = qn
        grad[i] = (outputs(x2[None], 0.0)["descent_rate"][0] - base) / 1e-6
    for i in (IV - 1, IV, IV + 1, IWUP - 1):
        x2 = x.copy()
        x2[i + 1] += 1e-6
        grad[i] = (outputs(x2[None], 0.0)["descent_rate"][0] - base) / 1e-6
    a = rng.normal(size=(N_E, N_E))
    P = a @ a.T
    assert descent_rate_std(x[None], P[None])[0] == pytest.approx(math.sqrt(grad @ P @ grad), rel=1e-5)


def _inputs(t: np.ndarray, accel: np.ndarray, gyro: np.ndarray, av: float, gv: float) -> Inputs3D:
    n = t.size
    return Inputs3D(t_imu=t, accel=accel, gyro=gyro, accel_var=np.full(n, av), gyro_var=np.full(n, gv),
                    t_baro=t[::5], pressure=np.full(t[::5].size, 9e4), baro_var=np.full(t[::5].size, 4.0))


def test_model_error_from_data_removes_the_sensor_noise_and_sees_the_motion() -> None:
    rng = np.random.default_rng(7)
    dt, n = 0.01, 6000
    t = np.arange(n) * dt
    sa, sg = 0.05, 0.002
    g = np.array([0.0, 0.0, 9.81])
    still = _inputs(t, rng.normal(0.0, sa, (n, 3)) + g, rng.normal(0.0, sg, (n, 3)), sa**2, sg**2)
    rate_psd, acc = model_error_from_data(still)
    assert rate_psd < 0.05 * sg / math.sqrt(dt) + 1e-3 and acc < 0.2 * sa
    amp, f = 3.0, 0.5  # rad/s, Hz: a swing the model would have to predict
    w = amp * np.sin(2.0 * np.pi * f * t)
    moving = _inputs(t, still.accel, still.gyro + w[:, None], sa**2, sg**2)
    rate_psd, _ = model_error_from_data(moving)
    expected = amp * 2.0 * np.pi * f * math.sqrt(dt) / math.sqrt(2.0)  # std of the steps / sqrt(dt)
    assert rate_psd == pytest.approx(expected, rel=0.05)


def test_hanging_system_sets_the_axis_a_steady_phase_hangs_along() -> None:
    system = load_system("firm_subscale_main")
    r = rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))  # rows: store axes in sensor axes
    same, how = hanging_system(system, np.tile(9.8 * r[2], (50, 1)), 9.80665)
    assert how is None and same is system
    tilted = math.cos(0.1) * r[2] + math.sin(0.1) * r[1]  # 5.7 deg off, about store x
    aligned, how = hanging_system(system, np.tile(9.8 * tilted, (50, 1)), 9.80665)
    ra = rpy_matrix(*np.radians(aligned.imu.mounting_rpy_deg))
    assert how == "aligned"
    assert ra[2] == pytest.approx(tilted, abs=1e-6) and ra[0] == pytest.approx(r[0], abs=1e-6)
    flipped, how = hanging_system(system, np.tile(-6.0 * r[2], (50, 1)), 9.80665)  # 0.6 g, other way up
    assert how == "turned"
    assert rpy_matrix(*np.radians(flipped.imu.mounting_rpy_deg))[2] == pytest.approx(-r[2], abs=1e-6)
    _, how = hanging_system(system, np.tile(-2.0 * r[2], (50, 1)), 9.80665)  # tumbling: no direction
    assert how is None


def test_phase_inputs_leave_out_saturated_samples_and_pressure_spikes() -> None:
    t = np.arange(1000) * 0.01
    accel = np.tile([0.0, 0.0, 9.81], (1000, 1))
    accel[100:103, 0] = 190.0
    inp = _inputs(t, accel, np.zeros((1000, 3)), 1e-3, 1e-6)
    pressure = inp.pressure.copy()
    pressure[50] += 3000.0
    inp = Inputs3D(**{**inp.__dict__, "pressure": pressure})
    part, left = phase_inputs(inp, 0.0, 10.0, Noise3D(accel_std=0.03, gyro_std=0.001, baro_std=2.0,
                                                       accel_limit_mps2=180.0, spike_pa=500.0))
    assert left == {"saturated": 3, "pressure_spike": 1}
    assert part.t_imu.size == 997 and part.t_baro.size == inp.t_baro.size - 1


def test_phases_on_refuses_a_bag_without_flight_phases(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    assert main(["make-bag", "--out", str(bag), "--duration", "2", "--imu-rate", "100", "--spin-rate-dps", "90",
                 "--seed", "2"]) == 0
    capsys.readouterr()
    assert main(["estimate3d", str(bag), "--out", str(tmp_path / "est"), "--phases", "on"]) == 1
    assert "no flight phase found" in capsys.readouterr().err


def test_a_sensors_file_gives_the_mounting_and_the_noise(tmp_path: Path,
                                                         nosecone: tuple[dict[str, Any], Path]) -> None:
    sensors = tmp_path / "sensors.yaml"
    assert main(["calibrate", str(NOSECONE), "--out", str(sensors)]) == 0
    out = tmp_path / "est"
    assert main(["estimate3d", str(NOSECONE), "--system", "firm_subscale", "--sensors", str(sensors),
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sensors"]["source"] == f"--sensors {sensors}"
    own = nosecone[0]["sensors"]["imu.mounting_rpy_deg"]
    assert summary["sensors"]["imu.mounting_rpy_deg"] == pytest.approx(own, abs=1e-3)
    for name, p in summary["phases"].items():
        assert p["resets"] == 0
        assert p["descent_rate_median_mps"] == pytest.approx(
            nosecone[0]["phases"][name]["descent_rate_median_mps"], abs=0.3)


def test_a_whole_flight_through_one_filter_resets_where_the_step_raises_and_goes_on(tmp_path: Path) -> None:
    """The airbrakes board's whole log (pad, boost, coast, drogue, main) through one 3-D filter
    with the main's system: the descent model diverges under the boost until a compiled step
    raises (numba's division by zero on the overflowed state; it aborted the run before). The
    compiled run and the Python-per-sample run reset at the same sample and go on, and
    `estimate3d --phases off` writes finite estimates for the rest of the log."""
    from parachute_ros.bag.reader import read_imu_baro_truth
    from parachute_ros.core.estimation3d.config import Config3D
    from parachute_ros.core.estimation3d.estimator import Estimator3D
    from parachute_ros.core.estimation3d.run import run_arrays, run_compiled

    bag = BAGS / "government_work_1_airbrakes"
    imu, baro, _ = read_imu_baro_truth(bag, "/imu/data", "/baro")
    system = load_system("firm_subscale_main")
    args = (imu.t, np.ascontiguousarray(imu.accel), np.ascontiguousarray(imu.gyro), 0.05**2, 0.005**2,
            baro.t, baro.pressure_pa, 9.0)
    runs = [run(Estimator3D(system, Config3D()), *args) for run in (run_compiled, run_arrays)]
    assert runs[0].counts.resets == runs[1].counts.resets >= 1
    assert runs[0].t.size == runs[1].t.size > 0.9 * imu.t.size
    assert np.allclose(runs[0].x, runs[1].x, rtol=1e-6, atol=1e-6)
    out = tmp_path / "whole"
    assert main(["estimate3d", str(bag), "--system", "firm_subscale_main", "--phases", "off", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resets"] >= 1
    with (out / "estimates.csv").open() as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    assert all(math.isfinite(float(v)) for r in rows[1:] for v in r if v != "")
