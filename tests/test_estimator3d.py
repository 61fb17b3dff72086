"""The 3-D quaternion UKF (parachute_ros.core.estimation3d): algebra, models, both paths, accuracy."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.cli.main import main
from parachute_ros.core.estimation3d.baseline import ahrs_tilt
from parachute_ros.core.estimation3d.config import Config3D, canopy_offset, filter_model
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import evaluate, truth_at
from parachute_ros.core.estimation3d.model import N_WORK, imu_dynamic
from parachute_ros.core.estimation3d.offline import Inputs3D, estimate
from parachute_ros.core.estimation3d.run import run_arrays, run_compiled
from parachute_ros.core.estimation3d.state import (
    IAW,
    IH,
    IV,
    IW,
    IWUP,
    N_X,
    from_error,
    grp_to_quat,
    quat_to_grp,
    to_error,
)
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.estimation3d.ukf import condition
from parachute_ros.core.model.kernel import VARIABLE
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


@pytest.fixture(scope="module")
def system():  # type: ignore[no-untyped-def]
    return load_system("default")


def test_grp_is_the_rotation_vector_to_first_order_and_round_trips() -> None:
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for angle in (1e-4, 0.3, 2.5):
        dq = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        p = np.empty(3)
        quat_to_grp(dq, p)
        # a = 1, f = 4: |p| = 4 tan(angle / 4)
        assert np.linalg.norm(p) == pytest.approx(4.0 * math.tan(angle / 4.0), rel=1e-12)
        back = np.empty(4)
        grp_to_quat(p, back)
        np.testing.assert_allclose(back, dq, atol=1e-14)
    q_ref = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    e = np.arange(21, dtype=float) * 0.01
    x = np.empty(N_X)
    from_error(e, q_ref, x)
    e2 = np.empty(21)
    to_error(x, q_ref, e2)
    np.testing.assert_allclose(e2, e, atol=1e-14)


def test_condition_repairs_a_failed_cholesky_and_keeps_a_good_matrix() -> None:
    good = np.diag([1.0, 2.0, 3.0])
    good[0, 1] = 0.1
    out = good.copy()
    assert condition(out, 1e-12) is False
    np.testing.assert_allclose(out, 0.5 * (good + good.T))
    bad = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # eigenvalue -1
    assert condition(bad, 1e-9) is True
    assert np.all(np.linalg.eigvalsh(bad) > 0.0)
    np.linalg.cholesky(bad)


def test_model_predicts_the_specific_force_of_a_spinning_coning_body(system) -> None:  # type: ignore[no-untyped-def]
    """At the true state the measurement model gives the simulated IMU's specific force,
    including the lever-arm terms, while the lateral specific force is far from zero (so reading
    it as gravity would tilt the estimate)."""
    d = drop3d(system, load_sensor_profile("ideal"), DropSpec(spin_dps=360.0, coning_deg=15.0, duration_s=3.0),
               rate_hz=100.0, seed=1)
    m = filter_model(system, Config3D(freeze_apparent_mass=False))
    assert m.k.d.prm[VARIABLE] != 0.0
    tr = d.truth
    work, c = np.empty(N_WORK), np.empty((3, 3))
    z = np.empty(6)
    errs, lateral = [], []
    for k in range(50, 300, 10):
        x = np.zeros(N_X)
        x[0:4] = [tr["q0"][k], tr["q1"][k], tr["q2"][k], tr["q3"][k]]
        x[IW:IW + 3] = [tr["p"][k], tr["q"][k], tr["r"][k]]
        x[IV:IV + 3] = [tr["u_r"][k], tr["v_r"][k], tr["w_r"][k]]
        x[IH] = tr["altitude"][k]
        assert imu_dynamic(m, x, z, work, c) == 0
        errs.append(np.abs(z[0:3] - d.imu.accel[k]).max())
        lateral.append(math.hypot(*d.imu.accel[k, 0:2]))
        np.testing.assert_allclose(z[3:6], d.imu.gyro[k], atol=1e-12)
    assert max(errs) < 2e-3  # m/s^2
    assert max(lateral) > 0.5  # m/s^2


def test_reference_path_gives_the_same_estimates_on_a_bag(tmp_path: Path, system) -> None:  # type: ignore[no-untyped-def]
    bag = make_drop_bag(system, load_sensor_profile("consumer"), tmp_path / "bag",
                        DropBagOptions(duration_s=1.5, imu_rate_hz=100.0, baro_rate_hz=50.0, seed=3,
                                       spin_rate_dps=360.0, coning_deg=15.0, wind_mps=5.0, turbulence_mps=1.0))
    from parachute_ros.bag.reader import read_baro_arrays, read_imu_arrays

    imu, baro = read_imu_arrays(bag.path), read_baro_arrays(bag.path)
    inputs = Inputs3D(imu.t, imu.accel, imu.gyro, imu.accel_cov[:, 0], imu.gyro_cov[:, 0], baro.t, baro.pressure_pa,
                      baro.variance_pa2)
    _, _, fast = estimate(system, inputs)
    _, _, ref = estimate(system, inputs, reference=True)
    assert fast.t.size == ref.t.size > 100
    np.testing.assert_allclose(ref.x, fast.x, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(ref.P, fast.P, rtol=0.0, atol=1e-6)


@pytest.fixture(scope="module")
def spinning_run(system):  # type: ignore[no-untyped-def]
    d = drop3d(system, load_sensor_profile("consumer"), DropSpec(spin_dps=90.0, coning_deg=15.0, duration_s=12.0),
               rate_hz=100.0, seed=2)
    est = Estimator3D(system)
    r = run_arrays(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                   d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    return d, est, r


def test_spinning_drop_accuracy_and_the_ahrs_baseline(system, spinning_run) -> None:  # type: ignore[no-untyped-def]
    d, est, r = spinning_run
    ev = evaluate(r.t, r.x, r.P, d.truth, canopy_offset(est.model), after_s=5.0)
    rms = ev["rms"]
    assert r.counts.resets == 0
    assert rms["tilt_deg"] < 1.5
    assert rms["total_alpha_deg"] < 3.0
    assert rms["descent_rate_mps"] < 0.3
    assert rms["horizontal_air_speed_mps"] < 0.5
    assert abs(rms["spin_rate_dps"]) < 1.0
    sel = d.imu.stamps_s >= d.imu.stamps_s[0] + 5.0
    tilt_b = ahrs_tilt(system, d.imu.stamps_s, d.imu.accel, d.imu.gyro)
    base = math.degrees(math.sqrt(np.mean((tilt_b[sel] - truth_at(d.truth, d.imu.stamps_s[sel])["tilt"]) ** 2)))
    assert 2.0 * rms["tilt_deg"] <= base


def test_compiled_loop_gives_the_per_sample_estimates(system, spinning_run) -> None:  # type: ignore[no-untyped-def]
    d, _, r = spinning_run
    n = 300
    est = Estimator3D(system)
    rc = run_compiled(est, d.imu.stamps_s[:n], d.imu.accel[:n], d.imu.gyro[:n], d.imu.accel_variance,
                      d.imu.gyro_variance, d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    k = rc.t.size
    assert k > 250
    np.testing.assert_allclose(rc.x, r.x[:k], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(rc.P, r.P[:k], rtol=0.0, atol=1e-9)
    assert rc.counts.imu == k - 1  # the first sample initialises
    np.testing.assert_allclose(rc.nis["imu"], r.nis["imu"][:k - 1], rtol=1e-9)


def test_gust_and_wind_states_stay_bounded(spinning_run) -> None:  # type: ignore[no-untyped-def]
    _, _, r = spinning_run
    assert np.all(np.abs(r.x[:, IWUP]) < 3.0)
    assert np.all(np.abs(r.x[:, IAW:IAW + 3]) < 10.0)
    assert np.all(np.linalg.eigvalsh(r.P[-1]) > 0.0)


def test_ahrs_baseline_reads_a_static_tilt(system) -> None:  # type: ignore[no-untyped-def]
    n = 400
    t = np.arange(n) * 0.01
    tilt = math.radians(30.0)
    # store axis up in the IMU axes (default mounting: store frame S); gravity reaction +g along up
    up_s = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    accel = np.tile(9.80665 * up_s, (n, 1))
    gyro = np.zeros((n, 3))
    out = ahrs_tilt(system, t, accel, gyro)
    assert math.degrees(out[-1]) == pytest.approx(30.0, abs=0.5)


def test_cli_estimate3d_writes_csv_and_summary(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    assert main(["make-bag", "--out", str(bag), "--duration", "3", "--imu-rate", "100", "--spin-rate-dps", "90",
                 "--coning-deg", "15", "--seed", "1"]) == 0
    out = tmp_path / "est"
    assert main(["estimate3d", str(bag), "--out", str(out), "--after", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["rms"]) >= {"tilt_deg", "total_alpha_deg", "horizontal_air_speed_mps", "descent_rate_mps"}
    assert summary["resets"] == 0
    assert summary["nees"]["dof"] == 10
    header = (out / "estimates.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "tilt_deg", "tilt_azimuth_deg"]
    assert main(["estimate3d", str(bag), "--out", str(out), "--config", '{"nope": 1}', "--force"]) == 1


def test_bad_config_names_the_field() -> None:
    with pytest.raises(Exception, match=r"estimator3d\.gust_tau_s"):
        Config3D(gust_tau_s=-1.0).validate()
