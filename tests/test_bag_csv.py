"""Generic CSV import with a YAML column mapping (config/import_maps/example.yaml)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import REPO, cli

from parachute_ros.bag.csv_import import import_csv
from parachute_ros.bag.errors import BagError
from parachute_ros.bag.reader import bag_topics, read_baro_arrays, read_imu_arrays, read_reference
from parachute_ros.core.errors import ConfigError

EXAMPLE = REPO / "config" / "import_maps" / "example.yaml"
CSV = """# logger v1, exported 2024
t_ms,ax,ay,az,gx,gy,gz,p_hpa,vz
0,0.01,0.02,-1.00,10,0,-5,898.76,-7.5
10,0.02,0.01,-1.01,20,1,-4,898.77,-7.6
10,0.02,0.01,-1.01,20,1,-4,898.77,-7.6
20,0.00,0.00,-0.99,30,2,-3,,-7.7
"""


def _csv(tmp_path: Path, text: str = CSV) -> Path:
    p = tmp_path / "log.csv"
    p.write_text(text)
    return p


def test_example_mapping_converts_units_signs_and_axes(tmp_path: Path) -> None:
    res = import_csv(_csv(tmp_path), EXAMPLE, tmp_path / "bag")
    assert res.rows == 4
    assert bag_topics(tmp_path / "bag") == {"/imu/data": ("sensor_msgs/msg/Imu", 3),
                                            "/baro": ("sensor_msgs/msg/FluidPressure", 2),
                                            "/reference/speed": ("geometry_msgs/msg/Vector3Stamped", 3)}
    imu = read_imu_arrays(tmp_path / "bag")
    g = 9.80665
    np.testing.assert_allclose(imu.accel, [[0.01 * g, -0.02 * g, 1.0 * g], [0.02 * g, -0.01 * g, 1.01 * g],
                                           [0.0, 0.0, 0.99 * g]])  # g -> m/s^2, y and z flipped
    np.testing.assert_allclose(imu.gyro[:, 0], np.radians([10, 20, 30]))  # deg/s -> rad/s
    np.testing.assert_allclose(imu.gyro[:, 2], np.radians([5, 4, 3]))
    np.testing.assert_allclose(imu.t, 1_700_000_000.0 + np.array([0.0, 0.01, 0.02]))  # ms + epoch_s
    np.testing.assert_allclose(imu.accel_cov[:, [0, 4, 8]], 1e-4)
    baro = read_baro_arrays(tmp_path / "bag")
    np.testing.assert_allclose(baro.pressure_pa, [89876.0, 89877.0])  # hPa -> Pa; empty field skipped
    np.testing.assert_allclose(baro.variance_pa2, 1.44)
    assert read_reference(tmp_path / "bag")["descent_rate"].tolist() == pytest.approx([7.5, 7.6, 7.7])
    assert any("1 rows with a repeated time stamp dropped" in n for n in res.notes)


def test_wrong_column_names_the_mapping_field(tmp_path: Path) -> None:
    text = CSV.replace("p_hpa", "pressure")
    with pytest.raises(BagError, match=r"mapping field baro\.column names column 'p_hpa', which is not in the CSV"):
        import_csv(_csv(tmp_path, text), EXAMPLE, tmp_path / "bag")
    res = cli("import-csv", str(_csv(tmp_path, text)), "--map", str(EXAMPLE), "--out", str(tmp_path / "bag2"))
    assert res.returncode == 1
    assert "columns are ['t_ms', 'ax', 'ay', 'az', 'gx', 'gy', 'gz', 'pressure', 'vz']" in res.stderr
    assert not (tmp_path / "bag2").exists()


def test_mapping_errors(tmp_path: Path) -> None:
    src = _csv(tmp_path)
    base = {"csv": {"comment": "#"}, "time": {"column": "t_ms", "unit": "ms"},
            "baro": {"column": "p_hpa", "unit": "hPa"}}
    with pytest.raises(ConfigError, match=r"baro\.unit: unknown pressure unit 'torr'"):
        import_csv(src, {**base, "baro": {"column": "p_hpa", "unit": "torr"}}, tmp_path / "a")
    with pytest.raises(ConfigError, match=r"unknown key 'colour'"):
        import_csv(src, {**base, "baro": {"column": "p_hpa", "unit": "hPa", "colour": 1}}, tmp_path / "b")
    with pytest.raises(ConfigError, match=r"time: required section is missing"):
        import_csv(src, {"csv": base["csv"], "baro": base["baro"]}, tmp_path / "c")
    with pytest.raises(ConfigError, match="nothing to import"):
        import_csv(src, {"csv": base["csv"], "time": base["time"]}, tmp_path / "d")
    with pytest.raises(BagError, match=r"time 10 repeats"):
        import_csv(src, {**base, "time": {"column": "t_ms", "unit": "s", "duplicates": "error"}}, tmp_path / "e")


def test_time_going_backwards_is_refused(tmp_path: Path) -> None:
    text = CSV.replace("\n20,", "\n5,")
    with pytest.raises(BagError, match=r"log.csv:6: time column 't_ms' goes backwards \(10 -> 5\)"):
        import_csv(_csv(tmp_path, text), EXAMPLE, tmp_path / "bag")


def test_semicolon_csv_in_seconds_with_kpa(tmp_path: Path) -> None:
    src = tmp_path / "semi.csv"
    src.write_text("time;p\n0.0;90.1\n0.5;90.0\n")
    import_csv(src, {"time": {"column": "time", "unit": "s"}, "baro": {"column": "p", "unit": "kPa"}}, tmp_path / "s")
    baro = read_baro_arrays(tmp_path / "s")
    np.testing.assert_allclose(baro.pressure_pa, [90100.0, 90000.0])
    assert math.isclose(baro.t[1] - baro.t[0], 0.5)
