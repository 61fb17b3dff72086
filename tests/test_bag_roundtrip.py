"""Bag write/read round trips: CDR layout, counts and rates, stamps, truth equal to simulate()."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from parachute_ros.bag import messages
from parachute_ros.bag.cdr import TAIL_DOUBLES, decode_series, encode_series, template_of
from parachute_ros.bag.reader import (
    _decode,
    _tail_of,
    bag_custom_data,
    bag_topics,
    read_baro_arrays,
    read_imu_arrays,
    read_raw,
    read_samples,
    read_truth,
)
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile, sample_variance
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

DURATION, IMU_HZ, BARO_HZ, TRUTH_HZ = 5.0, 200.0, 25.0, 50.0


def _template(msgtype: str, frame: str) -> object:
    if msgtype == messages.IMU:
        return messages.imu_message(0, frame)
    if msgtype == messages.FLUID_PRESSURE:
        return messages.fluid_pressure_message(0, frame)
    if msgtype == messages.VECTOR3_STAMPED:
        return messages.vector3_stamped_message(0, frame)
    return messages.odometry_message(0, frame, "child_" + frame)


@pytest.mark.parametrize("msgtype", sorted(TAIL_DOUBLES))
@pytest.mark.parametrize("frame", ["", "imu_link", "a_much_longer_frame_name_x"])
def test_vectorised_cdr_equals_typestore(msgtype: str, frame: str) -> None:
    rng = np.random.default_rng(0)
    k = TAIL_DOUBLES[msgtype]
    stamps = np.array([0, 1_700_000_000_123_456_789, 42], dtype=np.int64)
    tail = rng.normal(size=(3, k))
    datas = encode_series(template_of(_template(msgtype, frame)), stamps, tail)
    for data, ns, row in zip(datas, stamps, tail, strict=True):
        msg = messages.deserialize(data, msgtype)
        assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == ns
        assert msg.header.frame_id == frame
        np.testing.assert_array_equal(_tail_of(msg, msgtype), row)
        assert messages.serialize(msg) == data  # byte-identical to the typestore serializer
    got_ns, got_tail, frames = decode_series(datas, k)
    np.testing.assert_array_equal(got_ns, stamps)
    np.testing.assert_array_equal(got_tail, tail)
    assert frames == [frame] * 3


def test_decode_mixed_frame_ids() -> None:
    names = ["a", "bb", "a", "cc", "bb"]
    datas = [messages.serialize(messages.vector3_stamped_message(i, f, x=i)) for i, f in enumerate(names)]
    ns, tail, frames = decode_series(datas, 3)
    assert frames == ["a", "bb", "a", "cc", "bb"]
    np.testing.assert_array_equal(ns, np.arange(5))
    np.testing.assert_array_equal(tail[:, 0], np.arange(5))


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def drop_bag(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> object:
    out = tmp_path_factory.mktemp("bags") / f"drop_{request.param}"
    return make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), out,
                         DropBagOptions(duration_s=DURATION, imu_rate_hz=IMU_HZ, baro_rate_hz=BARO_HZ,
                                        truth_rate_hz=TRUTH_HZ, seed=11, storage=request.param))


def test_counts_and_rates_as_requested(drop_bag: object) -> None:
    topics = bag_topics(drop_bag.path)
    assert topics["/imu/data"] == ("sensor_msgs/msg/Imu", int(DURATION * IMU_HZ) + 1)
    assert topics["/baro"] == ("sensor_msgs/msg/FluidPressure", int(DURATION * BARO_HZ) + 1)
    for t in ("/truth/pitch", "/truth/angle_of_attack", "/truth/descent_rate", "/truth/apparent_mass"):
        assert topics[t] == ("geometry_msgs/msg/Vector3Stamped", int(DURATION * TRUTH_HZ) + 1)
    assert topics["/truth/odometry"][1] == int(DURATION * TRUTH_HZ) + 1
    imu, baro = read_imu_arrays(drop_bag.path), read_baro_arrays(drop_bag.path)
    assert np.mean(np.diff(imu.t)) == pytest.approx(1 / IMU_HZ, rel=1e-4)
    assert np.mean(np.diff(baro.t)) == pytest.approx(1 / BARO_HZ, rel=1e-3)
    assert np.all(np.diff(imu.t) > 0) and np.all(np.diff(baro.t) > 0)


def test_header_stamps_equal_receive_times(drop_bag: object) -> None:
    with Reader(drop_bag.path) as reader:
        for conn, ns, data in reader.messages():
            msg = messages.deserialize(data, conn.msgtype)
            assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == ns, conn.topic


def test_samples_round_trip(drop_bag: object) -> None:
    samples = read_samples(drop_bag.path)
    t = np.array([s.t for s in samples])
    assert np.all(np.diff(t) >= 0)
    imus = [s for s in samples if isinstance(s, ImuSample)]
    baros = [s for s in samples if isinstance(s, BaroSample)]
    assert len(imus) == int(DURATION * IMU_HZ) + 1 and len(baros) == int(DURATION * BARO_HZ) + 1
    np.testing.assert_array_equal([s.accel for s in imus], drop_bag.imu.accel)
    np.testing.assert_array_equal([s.gyro for s in imus], drop_bag.imu.gyro)
    np.testing.assert_array_equal([s.pressure_pa for s in baros], drop_bag.baro.pressure_pa)
    prof = load_sensor_profile("consumer").imu
    assert all(s.orientation is None and s.orientation_cov is None and s.frame_id == "imu_link" for s in imus)
    cov = np.array(imus[0].accel_cov).reshape(3, 3)
    np.testing.assert_allclose(cov, np.eye(3) * sample_variance(prof.accel, IMU_HZ))
    assert baros[0].variance_pa2 == pytest.approx(1.2**2 + 1 / 12)


def test_truth_equals_simulate_output(drop_bag: object) -> None:
    truth = read_truth(drop_bag.path)
    sim = simulate(load_system("cruciform_4to1"), SimulationOptions(duration_s=DURATION, output_dt_s=1 / IMU_HZ))
    idx = np.arange(0, sim.t.size, int(IMU_HZ / TRUTH_HZ))
    for name in ("x_e", "altitude", "theta", "u", "w", "q", "q_dot", "alpha", "descent_rate", "speed", "k11",
                 "k33", "delta"):
        np.testing.assert_array_equal(truth[name], sim[name][idx], err_msg=name)
    np.testing.assert_allclose(truth["t_sim"], sim.t[idx], atol=1e-9)
    lateral = sim["u"] * np.cos(sim["theta"]) + sim["w"] * np.sin(sim["theta"])
    np.testing.assert_allclose(truth["lateral_velocity"], lateral[idx], rtol=1e-12, atol=1e-12)
    # the odometry pose encodes the same pitch (rotation by -theta about ENU north) and position
    _, odo, frames = _decode(read_raw(drop_bag.path, {"/truth/odometry": messages.ODOMETRY})["/truth/odometry"][1],
                             messages.ODOMETRY)
    np.testing.assert_allclose(-2 * np.arctan2(odo[:, 4], odo[:, 6]), sim["theta"][idx], atol=1e-14)
    np.testing.assert_array_equal(odo[:, [0, 2]], np.column_stack([sim["x_e"][idx], sim["altitude"][idx]]))
    assert set(frames) == {"world"}


def test_metadata_records_the_run(drop_bag: object) -> None:
    data = bag_custom_data(drop_bag.path)
    assert data["parachute_ros.system"] == "cruciform_4to1" and data["parachute_ros.seed"] == "11"
    draws = json.loads(data["parachute_ros.sensor_draws"])
    np.testing.assert_allclose(draws["gyro_bias_t0_radps"], drop_bag.imu.gyro_bias[0])


def test_mcap_embeds_schemas_and_compresses(tmp_path: Path) -> None:
    bag = make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), tmp_path / "b",
                        DropBagOptions(duration_s=1.0, storage="mcap"))
    raw = (bag.path / "b.mcap").read_bytes()
    assert raw.startswith(b"\x89MCAP0\r\n") and raw.endswith(b"\x89MCAP0\r\n")
    for schema in (b"sensor_msgs/msg/Imu", b"nav_msgs/msg/Odometry", b"geometry_msgs/msg/Vector3Stamped"):
        assert schema in raw
    assert b"ros2msg" in raw and b"zstd" in raw
    assert b"float64[9] linear_acceleration_covariance" in raw  # the message definition itself
    meta = (bag.path / "metadata.yaml").read_text()
    assert "version: 9" in meta and "storage_identifier: mcap" in meta


def test_seed_reproducible(tmp_path: Path) -> None:
    opts = {"duration_s": 1.0, "imu_rate_hz": 100.0}
    a = make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), tmp_path / "a",
                      DropBagOptions(seed=3, **opts))
    b = make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), tmp_path / "b",
                      DropBagOptions(seed=3, **opts))
    c = make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), tmp_path / "c",
                      DropBagOptions(seed=4, **opts))
    ia, ib, ic = (read_imu_arrays(x.path) for x in (a, b, c))
    np.testing.assert_array_equal(ia.accel, ib.accel)
    np.testing.assert_array_equal(ia.t, ib.t)
    assert not np.array_equal(ia.accel, ic.accel)


def test_fast_mcap_path_equals_rosbags_iteration(drop_bag: object, monkeypatch: pytest.MonkeyPatch) -> None:
    import parachute_ros.bag.reader as reader_module

    wanted = {"/imu/data": messages.IMU, "/baro": messages.FLUID_PRESSURE, "/truth/pitch": None}
    fast = read_raw(drop_bag.path, wanted)
    monkeypatch.setattr(reader_module, "raw_messages", lambda reader, topics: None)
    slow = read_raw(drop_bag.path, wanted)
    assert fast.keys() == slow.keys() == set(wanted)
    for topic in wanted:
        np.testing.assert_array_equal(fast[topic][0], slow[topic][0])
        assert [bytes(d) for d in fast[topic][1]] == [bytes(d) for d in slow[topic][1]]


@pytest.mark.slow
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reading_300_s_at_400_hz_gives_every_sample_in_order(tmp_path: Path, storage: str) -> None:
    """A full-size bag (135 000 messages) reads completely and in stamp order. Its speed is a
    benchmark figure (benchmarks/bench_estimate.py prints read_series), not asserted here: a wall-clock
    bound failed under CI load (4.36 s against 4.0 s)."""
    from parachute_ros.bag.writer import BagWriter

    n, nb = 120_000, 15_000
    rng = np.random.default_rng(0)
    ns = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 2_500_000
    tail = np.zeros((n, 37))
    tail[:, 3], tail[:, 4] = 1.0, -1.0
    tail[:, 13:16], tail[:, 25:28] = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    nsb = ns[::8]
    with BagWriter(tmp_path / "big", storage=storage) as w:
        w.add_topic("/imu/data", messages.IMU)
        w.add_topic("/baro", messages.FLUID_PRESSURE)
        w.write_many("/imu/data", ns.tolist(),
                     encode_series(template_of(messages.imu_message(0, "imu_link")), ns, tail))
        w.write_many("/baro", nsb.tolist(), encode_series(template_of(messages.fluid_pressure_message(0, "baro_link")),
                                                          nsb, rng.normal(size=(nb, 2))))
    samples = read_samples(tmp_path / "big")
    assert len(samples) == n + nb
    imus = [s for s in samples if isinstance(s, ImuSample)]
    assert [s.accel for s in imus[:9]] == [tuple(r) for r in tail[:9, 25:28].tolist()]
    assert isinstance(samples[0], ImuSample) and isinstance(samples[1], BaroSample)  # equal stamps: IMU first
    stamps = np.array([s.t for s in samples])
    assert np.all(np.diff(stamps) >= 0.0)
