"""3-D synthetic drops: the ideal IMU reads the truth motion, the truth carries the 3-D state."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import cli

from parachute_ros.bag.reader import bag_custom_data, read_imu_arrays, read_truth
from parachute_ros.core.model.kinematics import imu_point_body, sensor_from_body
from parachute_ros.core.model.system import load_system

G0 = 9.80665


def _quat_matrix(x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


@pytest.mark.parametrize(("spin", "wind"), [(0.0, 0.0), (90.0, 5.0), (360.0, 5.0), (360.0, 0.0)])
def test_make_bag_3d_imu_matches_the_truth_motion(tmp_path: Path, spin: float, wind: float) -> None:
    out = tmp_path / "drop3d"
    res = cli("make-bag", "--system", "default", "--sensors", "ideal", "--duration", "6", "--out", str(out),
              "--spin-rate-dps", str(spin), "--coning-deg", "15", "--wind-mps", str(wind),
              "--wind-direction-deg", "250", "--turbulence-mps", "1", "--seed", "4")
    assert res.returncode == 0, res.stderr
    truth = read_truth(out)
    assert truth is not None
    imu = read_imu_arrays(out, "/imu/data")
    idx = np.searchsorted(imu.t, truth["t"])
    assert np.array_equal(imu.t[idx], truth["t"])  # ideal profile: no jitter, truth on the IMU grid
    system = load_system("default")
    # recompute the IMU from the truth topics: store frame S, lever arm, mounting
    r_es = _quat_matrix(truth["orientation_x"], truth["orientation_y"], truth["orientation_z"],
                        truth["orientation_w"])
    assert np.allclose(np.einsum("nij,nkj->nik", r_es, r_es), np.eye(3), atol=1e-12)
    om_s = np.column_stack([truth["p"], -truth["q"], -truth["r"]])
    om_dot_s = np.column_stack([truth["angular_accel_x"], truth["angular_accel_y"], truth["angular_accel_z"]])
    acc_s = np.column_stack([truth["accel_x"], truth["accel_y"], truth["accel_z"]])
    d = np.diag([1.0, -1.0, -1.0])
    point_s = d @ imu_point_body(system)
    a_p = acc_s + np.cross(om_dot_s, point_s) + np.cross(om_s, np.cross(om_s, point_s))
    g_s = -G0 * r_es[:, 2, :]  # ENU down (0, 0, -1) in S: -(third row of R_ENU_S)
    f_s = a_p - g_s
    r_sensor_s = sensor_from_body(system) @ d
    np.testing.assert_allclose(imu.accel[idx], f_s @ r_sensor_s.T, atol=1e-6)
    np.testing.assert_allclose(imu.gyro[idx], om_s @ r_sensor_s.T, atol=1e-6)
    # the truth carries the 3-D state
    assert truth["alpha_t"][0] == pytest.approx(math.acos(math.cos(math.radians(10)) * math.cos(math.radians(15))),
                                                abs=1e-9)
    np.testing.assert_allclose(truth["spin_rate"][0], math.radians(spin), atol=1e-12)
    np.testing.assert_allclose(truth["spin_rate"], -truth["r"], atol=0)
    speed = np.hypot(truth["wind_east"], truth["wind_north"])
    assert abs(float(np.mean(speed)) - wind) < 1.5  # 1 m/s turbulence about the steady wind
    assert np.std(truth["wind_up"]) > 0.05
    heading = math.degrees(math.atan2(-float(np.mean(truth["wind_east"])), -float(np.mean(truth["wind_north"]))))
    if wind > 0:
        assert heading % 360.0 == pytest.approx(250.0, abs=20.0)  # comes from 250 deg
    assert np.max(truth["tilt"]) > math.radians(10.0)
    assert np.ptp(truth["north"]) > 0.1  # the motion leaves the initial plane
    assert "spin_rate_dps" in bag_custom_data(out)["parachute_ros.options"]


def test_planar_bag_has_no_3d_topics_nor_options(tmp_path: Path) -> None:
    out = tmp_path / "planar"
    assert cli("make-bag", "--system", "cruciform_4to1", "--sensors", "ideal", "--duration", "1",
               "--out", str(out)).returncode == 0
    truth = read_truth(out)
    assert truth is not None and "alpha_t" not in truth and "orientation_w" not in truth
    assert "spin_rate_dps" not in bag_custom_data(out)["parachute_ros.options"]


def test_make_bag_refuses_bad_3d_options_naming_them(tmp_path: Path) -> None:
    base = ("make-bag", "--system", "default", "--sensors", "ideal", "--duration", "1")
    res = cli(*base, "--out", str(tmp_path / "a"), "--wind-mps", "-1")
    assert res.returncode == 1
    assert "wind.speed_mps: must be a finite number >= 0, got -1.0" in res.stderr
    res = cli(*base, "--out", str(tmp_path / "b"), "--coning-deg", "95")
    assert res.returncode == 1
    assert "simulation.coning_deg: must be within (-90, 90), got 95.0" in res.stderr
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
