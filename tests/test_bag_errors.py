"""Bad input gives a clear BagError / non-zero exit: missing, corrupt, empty, wrong topic or type, outputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ros_helpers import cli

from parachute_ros.bag.errors import BagError
from parachute_ros.bag.messages import IMU
from parachute_ros.bag.reader import read_imu_arrays, read_samples, read_truth
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.bag.writer import BagWriter
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


def _bag(tmp_path: Path, storage: str = "mcap", name: str = "bag") -> Path:
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), tmp_path / name,
                  DropBagOptions(duration_s=2.0, imu_rate_hz=100.0, storage=storage))
    return tmp_path / name


def test_missing_bag(tmp_path: Path) -> None:
    missing = tmp_path / "nope"
    with pytest.raises(BagError, match=rf"bag '{missing}': no such file or directory"):
        read_samples(missing)
    res = cli("play", str(missing))
    assert res.returncode == 1 and "no such file or directory" in res.stderr


def test_directory_that_is_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"not a rosbag2 bag \(no metadata.yaml in the directory\)"):
        read_samples(tmp_path)


def test_empty_bag(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "empty") as w:
        w.add_topic("/imu/data", IMU)
    with pytest.raises(BagError, match="contains no messages"):
        read_samples(tmp_path / "empty")


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_truncated_or_corrupt_storage(tmp_path: Path, storage: str) -> None:
    bag = _bag(tmp_path, storage)
    data_file = next(f for f in bag.iterdir() if f.suffix in (".mcap", ".db3"))
    raw = data_file.read_bytes()
    data_file.write_bytes(raw[: len(raw) // 2] if storage == "mcap" else b"\x00garbage" * 1000)
    with pytest.raises(BagError, match=rf"bag '{bag}': .*corrupt or truncated"):
        read_samples(bag)


def test_missing_topic_lists_the_topics(tmp_path: Path) -> None:
    bag = _bag(tmp_path)
    with pytest.raises(BagError, match=r"no topic '/store/imu'; topics in the bag: \['/baro', '/imu/data', "):
        read_samples(bag, imu_topic="/store/imu")
    samples = read_samples(bag, imu_topic="/store/imu", missing="skip")
    assert samples and all(type(s).__name__ == "BaroSample" for s in samples)
    res = cli("play", str(bag), "--topics", "/store/imu", "--wait-for-subscribers", "0")
    assert res.returncode == 1 and "no topic '/store/imu'" in res.stderr


def test_wrong_message_type(tmp_path: Path) -> None:
    bag = _bag(tmp_path)
    with pytest.raises(BagError, match=r"topic '/baro' has type 'sensor_msgs/msg/FluidPressure', "
                                       r"expected 'sensor_msgs/msg/Imu'"):
        read_imu_arrays(bag, "/baro")


def test_truth_absent_is_none(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as w:
        from parachute_ros.bag.messages import imu_message, serialize

        w.add_topic("/imu/data", IMU)
        w.write("/imu/data", 5, serialize(imu_message(5, "imu_link")))
    assert read_truth(tmp_path / "b") is None
    assert read_imu_arrays(tmp_path / "b").t.tolist() == [5e-9]


def test_existing_output_needs_force(tmp_path: Path) -> None:
    bag = _bag(tmp_path)
    csv = tmp_path / "log.csv"
    csv.write_text("t,p\n0,90000\n1,89990\n")
    mapping = tmp_path / "m.yaml"
    mapping.write_text("time: {column: t, unit: s}\nbaro: {column: p, unit: Pa}\n")
    res = cli("import-csv", str(csv), "--map", str(mapping), "--out", str(bag))
    assert res.returncode == 1
    assert f"output bag {str(bag)!r} already exists; pass --force to overwrite it" in res.stderr
    assert read_imu_arrays(bag).t.size == 201  # untouched
    assert cli("import-csv", str(csv), "--map", str(mapping), "--out", str(bag), "--force").returncode == 0
    assert np.allclose([s.pressure_pa for s in read_samples(bag, imu_topic=None)], [90000, 89990])


def test_force_never_deletes_a_directory_that_is_not_a_bag(tmp_path: Path) -> None:
    precious = tmp_path / "data"
    precious.mkdir()
    (precious / "thesis.tex").write_text("x")
    with pytest.raises(BagError, match="is a non-empty directory that is not a bag"):
        BagWriter(precious, force=True)
    assert (precious / "thesis.tex").exists()


def test_bad_csv_for_altos(tmp_path: Path) -> None:
    src = tmp_path / "x.csv"
    src.write_text("a,b\n1,2\n")
    res = cli("import-altos", str(src), "--out", str(tmp_path / "o"))
    assert res.returncode == 1 and "not an AltOS CSV export: no column 'time'" in res.stderr
    res = cli("import-altos", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o"))
    assert res.returncode == 1 and "no such file" in res.stderr
