"""``parachute-ros calibrate`` on synthetic bags with known truth (issue 18): noise densities within
20 %, the gyro bias within 2 sigma, the mounting's symmetry axis exactly; refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from parachute_ros.bag.reader import read_series
from parachute_ros.bag.synthetic import DropBag, DropBagOptions, make_drop_bag
from parachute_ros.cli.calibrate import calibrate_series
from parachute_ros.cli.main import main
from parachute_ros.core.model.kinematics import rpy_matrix
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.calibration import Calibration, mounting_from_axes
from parachute_ros.core.sensors.calibration_file import load_sensors_file, profile_updates
from parachute_ros.core.sensors.models import SensorProfile, baro_variance, load_sensor_profile

Case = tuple[str, SensorProfile, DropBag, list[float], Calibration]
CASES = [("consumer", 11), ("consumer", 12), ("tactical", 13), ("tactical", 14)]


def _mounting(seed: int) -> list[float]:
    """A random axis-aligned mounting (one of the 24 rotations) drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return [float(v) for v in rng.choice([0.0, 90.0, 180.0, 270.0], 3)]


def _bag(root: Path, profile: str, seed: int, *, still_s: float = 30.0) -> tuple[Path, DropBag, list[float]]:
    mounting = _mounting(seed)
    system = load_system("cruciform_4to1", overrides={"imu.mounting_rpy_deg": mounting})
    path = root / f"{profile}_{seed}"
    bag = make_drop_bag(system, load_sensor_profile(profile), path,
                        DropBagOptions(duration_s=10.0, still_s=still_s, truth_rate_hz=50.0, seed=seed))
    return path, bag, mounting


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> list[Case]:
    root = tmp_path_factory.mktemp("calib")
    out = []
    for profile, seed in CASES:
        path, bag, mounting = _bag(root, profile, seed)
        out.append((profile, load_sensor_profile(profile), bag, mounting, calibrate_series(read_series(path))))
    return out


def test_noise_densities_within_20_percent(calibrated: list[Case]) -> None:
    for name, profile, _, _, cal in calibrated:
        assert cal.still_s is not None and cal.still_s[1] - cal.still_s[0] > 25.0, name
        assert cal.accel_density == pytest.approx(profile.imu.accel.noise_density, rel=0.2), name
        assert cal.gyro_density == pytest.approx(profile.imu.gyro.noise_density, rel=0.2), name
        assert cal.baro_noise_pa == pytest.approx(math.sqrt(baro_variance(profile.baro)), rel=0.2), name


def test_gyro_bias_within_two_sigma(calibrated: list[Case]) -> None:
    """Against the true bias averaged over the still segment used (it walks: bias_random_walk)."""
    z = []
    for _, _, bag, _, cal in calibrated:
        t = bag.imu.stamps_s + 1.7e9  # make-bag's epoch
        sel = (t >= cal.still_s[0]) & (t <= cal.still_s[1])
        truth = bag.imu.gyro_bias[sel].mean(axis=0)
        z += list((np.array(cal.gyro_bias_rps) - truth) / cal.gyro_bias_std_rps)
    z_abs = np.abs(np.array(z))
    assert np.count_nonzero(z_abs <= 2.0) >= len(z) - 1 and np.all(z_abs <= 3.0), z


def test_mounting_symmetry_axis_exactly_and_pitch_axis_up_to_its_sign(calibrated: list[Case]) -> None:
    for name, _, _, mounting, cal in calibrated:
        truth = rpy_matrix(*np.radians(mounting))  # rows: store axes in sensor coordinates
        found = rpy_matrix(*np.radians(cal.mounting_rpy_deg))
        assert np.allclose(found[2], truth[2], atol=1e-9), (name, mounting, cal.mounting_rpy_deg)
        assert np.allclose(np.abs(found[1]), np.abs(truth[1]), atol=1e-9), (name, mounting)
        assert cal.symmetry_axis in ("+x", "-x", "+y", "-y", "+z", "-z")


def test_mounting_from_axes_covers_all_24_rotations() -> None:
    for sym in ("+x", "-x", "+y", "-y", "+z", "-z"):
        for pitch in ("+x", "-x", "+y", "-y", "+z", "-z"):
            if pitch[1] == sym[1]:
                continue
            r = rpy_matrix(*np.radians(mounting_from_axes(sym, pitch)))
            e = {a: np.eye(3)["xyz".index(a[1])] * (1.0 if a[0] == "+" else -1.0) for a in (sym, pitch)}
            assert np.allclose(r[2], e[sym]) and np.allclose(r[1], e[pitch])


def test_cli_writes_a_sensor_profile_estimate_takes(calibrated: list[Case], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    bag = calibrated[0][2].path
    out = tmp_path / "sensors.yaml"
    assert main(["calibrate", str(bag), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "still segment: -30.00" in text and "mounting: imu.mounting_rpy_deg" in text
    profile, calib = load_sensors_file(out)
    assert calib["mounting_rpy_deg"] == list(calibrated[0][4].mounting_rpy_deg)
    updates = profile_updates(profile, imu_rate_hz=400.0)
    sigma = calibrated[0][4].accel_density * math.sqrt(200.0)
    assert updates["accel.noise_std"] == pytest.approx(sigma, rel=1e-6)
    assert yaml.safe_load(out.read_text())["calibration"]["source"] == bag.name


def test_refuses_when_the_log_cannot_tell(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No still segment: the noise comes from the descent's residuals (said so), the gyro bias is
    not given; a bag of only a few samples: refused, nothing written."""
    path, _, _ = _bag(tmp_path, "consumer", 21, still_s=0.0)
    cal = calibrate_series(read_series(path))
    assert cal.still_s is None and cal.gyro_bias_rps is None
    assert "upper bound" in cal.how["imu_noise"]
    assert any("gyro bias: cannot tell" in n for n in cal.notes)
    short = tmp_path / "short"
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), short,
                  DropBagOptions(duration_s=0.02, imu_rate_hz=100.0, baro_rate_hz=50.0, truth_rate_hz=50.0))
    out = tmp_path / "none.yaml"
    assert main(["calibrate", str(short), "--out", str(out)]) != 0
    assert "cannot tell the noise of the IMU and barometer" in capsys.readouterr().err
    assert not out.exists()
