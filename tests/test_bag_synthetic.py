"""Physics of the synthetic drop bags: specific force, gyro sign, barometer, mounting, apparent mass."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import cli

from parachute_ros.bag.reader import bag_custom_data, read_baro_arrays, read_imu_arrays, read_truth
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.dynamics import ModelParams, external_forces
from parachute_ros.core.model.kinematics import imu_point_body
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile, white_noise_std

NOISE_ONLY = {
    "name": "noise only",
    "imu": {"rate_hz": 400.0, "accel": {"noise_density": 6.865e-4}, "gyro": {"noise_density": 4.887e-5}},
    "baro": {"rate_hz": 50.0},
}


def _steady(tmp_path: Path, sensors: object, name: str = "b") -> object:
    profile = load_sensor_profile(sensors)
    return make_drop_bag(load_system("cruciform_4to1"), profile, tmp_path / name,
                         DropBagOptions(duration_s=20.0, initial_pitch_deg=0.0, truth_rate_hz=400.0, seed=1))


def test_steady_descent_accelerometer_reads_the_aerodynamic_deceleration(tmp_path: Path) -> None:
    bag = _steady(tmp_path, "ideal")
    system = load_system("cruciform_4to1")
    imu, truth = read_imu_arrays(bag.path), read_truth(bag.path)
    assert imu.t.size == truth["t"].size
    p = ModelParams.from_system(system, gravity=False)
    rho = atmosphere.density(truth["altitude"] - p.z_c * np.cos(truth["theta"]))
    f = external_forces(p, rho, truth["theta"], truth["u"], truth["w"], truth["q"])
    aero_decel = np.hypot(f.Fx, f.Fz) / system.mass_kg
    measured = np.linalg.norm(imu.accel, axis=1)
    late = truth["t_sim"] > 2.0
    np.testing.assert_allclose(measured[late], aero_decel[late], rtol=2e-3)
    assert np.mean(measured[late]) == pytest.approx(system.gravity_mps2, rel=2e-3)  # about g at terminal speed
    assert np.all(imu.accel[late, 2] > 0.99 * system.gravity_mps2)  # +g on the upward z axis (REP-145)
    assert np.max(np.abs(imu.gyro)) == 0.0  # no rotation in a vertical steady descent


def test_steady_descent_statistics_with_sensor_noise(tmp_path: Path) -> None:
    bag = _steady(tmp_path, NOISE_ONLY)
    imu = read_imu_arrays(bag.path)
    n = imu.t.size
    g_sigma, a_sigma = white_noise_std(4.887e-5, 400.0), white_noise_std(6.865e-4, 400.0)
    assert np.all(np.abs(imu.gyro.mean(axis=0)) < 4 * g_sigma / math.sqrt(n))
    assert np.std(imu.gyro, axis=0) == pytest.approx([g_sigma] * 3, rel=0.03)
    assert np.mean(imu.accel[:, 2]) == pytest.approx(9.80665, rel=2e-3)
    assert np.std(imu.accel[:, 0]) == pytest.approx(a_sigma, rel=0.03)


def test_gyro_integrates_to_the_pitch_change(tmp_path: Path) -> None:
    bag = make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("ideal"), tmp_path / "osc",
                        DropBagOptions(duration_s=6.0, initial_pitch_deg=15.0, truth_rate_hz=400.0))
    imu, truth = read_imu_arrays(bag.path), read_truth(bag.path)
    # store frame S is FLU: y_S = -y_B, so the gyro y axis reads -q
    dt = np.diff(imu.t)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (imu.gyro[1:, 1] + imu.gyro[:-1, 1]) * dt)])
    np.testing.assert_allclose(-integral, truth["theta"] - truth["theta"][0], atol=2e-4)
    assert np.ptp(truth["theta"]) > 0.1  # it does oscillate


def test_mounting_rotation_flips_the_axes(tmp_path: Path) -> None:
    system = load_system("cruciform_4to1", overrides=["imu.mounting_rpy_deg=[180, 0, 0]"])
    bag = make_drop_bag(system, load_sensor_profile("ideal"), tmp_path / "flip",
                        DropBagOptions(duration_s=3.0, initial_pitch_deg=0.0))
    imu = read_imu_arrays(bag.path)
    assert np.all(imu.accel[:, 2] < -0.99 * 9.80665)  # upside down: z reads -g


def test_barometer_reads_the_pressure_at_the_imu(tmp_path: Path) -> None:
    system = load_system("cruciform_4to1")
    bag = make_drop_bag(system, load_sensor_profile("ideal"), tmp_path / "baro",
                        DropBagOptions(duration_s=5.0, initial_pitch_deg=10.0, baro_rate_hz=50.0, truth_rate_hz=100.0))
    baro, truth = read_baro_arrays(bag.path), read_truth(bag.path)
    xp, _, zp = imu_point_body(system)
    t_truth = np.round(truth["t_sim"] * 1000).astype(int)
    t_baro = np.round((baro.t - baro.t[0]) * 1000).astype(int)
    common, i_truth, i_baro = np.intersect1d(t_truth, t_baro, return_indices=True)
    assert common.size == baro.t.size
    h_imu = (truth["altitude"] + xp * np.sin(truth["theta"]) - zp * np.cos(truth["theta"]))[i_truth]
    np.testing.assert_allclose(atmosphere.altitude_from_pressure(baro.pressure_pa[i_baro]), h_imu, atol=1e-3)
    assert np.all(baro.variance_pa2 == 0.0)


def test_make_bag_cli_apparent_mass_table_and_refusal(tmp_path: Path) -> None:
    out = tmp_path / "cli_bag"
    args = ["make-bag", "--system", "cruciform_4to1", "--duration", "2", "--imu-rate", "100", "--truth-rate", "50",
            "--apparent-mass", "table", "--out", str(out), "--sensors", "tactical", "--seed", "2"]
    res = cli(*args)
    assert res.returncode == 0, res.stderr
    assert "wrote" in res.stdout and "/imu/data" in res.stdout
    data = bag_custom_data(out)
    assert data["parachute_ros.apparent_mass"] != load_system("cruciform_4to1").apparent_mass.label
    assert data["parachute_ros.sensors"] == "tactical"
    truth = read_truth(out)
    assert np.ptp(truth["k11"]) > 0.0  # variable apparent mass
    again = cli(*args)
    assert again.returncode == 1
    assert f"output bag {str(out)!r} already exists; pass --force to overwrite it" in again.stderr
    assert cli(*args, "--force").returncode == 0


def test_make_bag_uses_variable_apparent_mass_unless_told_as_is(tmp_path: Path) -> None:
    base = ["make-bag", "--system", "cruciform_4to1", "--duration", "1", "--imu-rate", "50", "--truth-rate", "50",
            "--sensors", "ideal"]
    assert cli(*base, "--out", str(tmp_path / "var")).returncode == 0
    assert cli(*base, "--apparent-mass", "as-is", "--out", str(tmp_path / "const")).returncode == 0
    var, const = read_truth(tmp_path / "var"), read_truth(tmp_path / "const")
    assert var is not None and const is not None
    assert np.ptp(var["k33"]) > 0.0  # the table: k varies with delta and alpha
    assert np.all(const["k33"] == 2.0) and np.all(const["k11"] == 1.3)  # the preset's constant paper values
