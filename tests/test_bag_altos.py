"""AltOS CSV import: the Prometheus TeleMetrum log, and a TeleMega-style export with IMU columns."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import cli

from parachute_ros.bag import messages
from parachute_ros.bag.altos import import_altos
from parachute_ros.bag.reader import (
    _decode,
    bag_topics,
    read_baro_arrays,
    read_imu_arrays,
    read_raw,
    read_reference,
    read_samples,
    read_vectors,
)
from parachute_ros.core.model import atmosphere

PROMETHEUS = (Path(__file__).resolve().parents[1] / "bags/prometheus_telemetrum/source"
              / "2022-06-24-serial-5115-flight-0001-TeleMetrum.csv")
needs_log = pytest.mark.skipif(not PROMETHEUS.exists(), reason="Prometheus TeleMetrum log not available")


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def prometheus(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> object:
    if not PROMETHEUS.exists():
        pytest.skip("Prometheus TeleMetrum log not available")
    return import_altos(PROMETHEUS, tmp_path_factory.mktemp("altos") / f"prom_{request.param}", storage=request.param)


@needs_log
def test_row_counts_after_deduplication(prometheus: object) -> None:
    assert prometheus.rows == 7081 and prometheus.unique_times == 5712  # SOURCE.md: 7081 rows, 5712 unique times
    topics = bag_topics(prometheus.path)
    for topic in ("/baro", "/altos/acceleration", "/reference/speed", "/reference/height"):
        assert topics[topic][1] == 5712
    assert "/imu/data" not in topics  # TeleMetrum: axial accelerometer only, no gyro
    assert topics["/altos/state"] == ("std_msgs/msg/String", 5)


@needs_log
def test_stamps_are_monotonic_and_dated_from_gps(prometheus: object) -> None:
    baro = read_baro_arrays(prometheus.path)
    assert np.all(np.diff(baro.t) > 0)
    start = dt.datetime.fromtimestamp(prometheus.epoch_ns / 1e9, tz=dt.UTC)
    assert (start.year, start.month, start.day, start.hour, start.minute) == (2022, 6, 24, 15, 17)
    samples = read_samples(prometheus.path, imu_topic=None)
    assert len(samples) == 5712 and samples[0].t == pytest.approx(prometheus.epoch_ns / 1e9 - 0.30, abs=1e-6)


@needs_log
def test_units_pascal_and_metres_per_second_squared(prometheus: object) -> None:
    baro = read_baro_arrays(prometheus.path)
    ref = read_reference(prometheus.path)
    t = baro.t - prometheus.epoch_ns / 1e9
    assert 86000 < baro.pressure_pa[0] < 87000  # pad at ~1320 m standard-atmosphere altitude, in Pa
    alt = atmosphere.altitude_from_pressure(baro.pressure_pa)
    descent = (t > 30) & (t < 220)
    assert np.max(np.abs(alt[descent] - ref["altitude_msl"][descent])) < 5.0  # AltOS altitude from the same Pa
    drogue = (ref["t"] - ref["t"][0] > 50.3) & (ref["t"] - ref["t"][0] < 90.3)
    assert np.mean(ref["vertical_speed"][drogue]) == pytest.approx(-28.7, abs=1.5)  # SOURCE.md drogue descent
    assert np.mean(ref["descent_rate"][drogue]) == pytest.approx(28.7, abs=1.5)
    ns, acc = read_vectors(prometheus.path, "/altos/acceleration")
    ta = (ns - prometheus.epoch_ns) * 1e-9
    spike = (ta > 158.0) & (ta < 161.0)
    assert np.max(acc[spike, 0]) == pytest.approx(142.0, abs=2.0)  # main opening spike, m/s^2
    np.testing.assert_allclose(acc[:, 1] - acc[:, 0], 9.80665)


@needs_log
def test_states_and_gps(prometheus: object) -> None:
    raw = read_raw(prometheus.path, {"/altos/state": messages.STRING, "/gps/fix": messages.NAV_SAT_FIX})
    names = [messages.deserialize(d, messages.STRING).data for d in raw["/altos/state"][1]]
    assert names == ["boost", "coast", "drogue", "main", "landed"]
    fixes = [messages.deserialize(d, messages.NAV_SAT_FIX) for d in raw["/gps/fix"][1]]
    assert len(fixes) > 100
    assert all(32.9 < f.latitude < 33.0 and -107.0 < f.longitude < -106.9 for f in fixes)
    assert max(f.altitude for f in fixes) > 4000  # GPS altitude column ('altitude_2'), m MSL


@needs_log
def test_cli_import_altos(tmp_path: Path) -> None:
    res = cli("import-altos", str(PROMETHEUS), "--out", str(tmp_path / "b"))
    assert res.returncode == 0, res.stderr
    assert "7081 rows, 5712 unique times (1369 repeated GPS rows dropped)" in res.stdout
    assert "no IMU columns" in res.stdout


_HEADER = ("#version,serial,flight,call,time,state,state_name,acceleration,pressure,altitude,height,speed,"
           "temperature,accel_x,accel_y,accel_z,gyro_roll,gyro_pitch,gyro_yaw,mag_x,mag_y,mag_z")
_ROWS = [
    "6, 1, 1,CALL,    10.00, 5,  drogue,   -1.00,  80000.00, 1900.0,  500.0,  -20.00, 20.0, "
    " 9.70,  0.10, -0.20,  90.00, -45.00,   0.00, 0, 0, 0",
    "6, 1, 1,CALL,    10.00, 5,  drogue,   -1.00,  80000.00, 1900.0,  500.0,  -20.00, 20.0, "
    " 9.70,  0.10, -0.20,  90.00, -45.00,   0.00, 0, 0, 0",
    "6, 1, 1,CALL,    10.05, 5,  drogue,   -1.10,  80010.00, 1899.0,  499.0,  -20.10, 20.0, "
    " 9.60,  0.20, -0.10, 180.00,   0.00,  30.00, 0, 0, 0",
]
TELEMEGA = "\n".join([_HEADER, *_ROWS]) + "\n"


def test_telemega_style_export_writes_imu(tmp_path: Path) -> None:
    src = tmp_path / "mega.csv"
    src.write_text(TELEMEGA)
    res = import_altos(src, tmp_path / "mega_bag", epoch_s=1_600_000_000.0)
    assert res.rows == 3 and res.unique_times == 2
    imu = read_imu_arrays(tmp_path / "mega_bag")
    np.testing.assert_allclose(imu.accel, [[9.7, 0.1, -0.2], [9.6, 0.2, -0.1]])
    np.testing.assert_allclose(imu.gyro, np.radians([[90.0, -45.0, 0.0], [180.0, 0.0, 30.0]]))  # deg/s -> rad/s
    assert np.all(imu.orientation_cov[:, 0] == -1.0)
    np.testing.assert_allclose(imu.t, [1_600_000_010.0, 1_600_000_010.05])
    raw = read_raw(tmp_path / "mega_bag", {"/baro": messages.FLUID_PRESSURE})["/baro"][1]
    ns, _, _ = _decode(raw, messages.FLUID_PRESSURE)
    assert ns.tolist() == [1_600_000_010_000_000_000, 1_600_000_010_050_000_000]
    assert math.isclose(read_reference(tmp_path / "mega_bag")["vertical_speed"][1], -20.1)


def test_telemega_without_imu_data_writes_no_imu(tmp_path: Path) -> None:
    src = tmp_path / "zero.csv"
    lines = TELEMEGA.splitlines()
    zeroed = [lines[0]]
    zeroed += [",".join(f if i < 13 else " 0.00" for i, f in enumerate(line.split(","))) for line in lines[1:]]
    src.write_text("\n".join(zeroed) + "\n")
    res = import_altos(src, tmp_path / "zero_bag")
    assert "/imu/data" not in bag_topics(tmp_path / "zero_bag")
    assert any("IMU columns hold no data" in n for n in res.notes)
    assert res.epoch_ns == 0 and any("no GPS time" in n for n in res.notes)
