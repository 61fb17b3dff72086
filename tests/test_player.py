"""Player and recorder over real DDS: subscribers and recorders run in other processes."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import REPO, cli, cli_popen, ros_env, start_probe

from parachute_ros.bag import messages
from parachute_ros.bag.reader import _decode, read_baro_arrays, read_imu_arrays, read_raw
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

pytestmark = pytest.mark.ros


def _bag(path: Path, *, duration: float, storage: str = "mcap") -> Path:
    make_drop_bag(load_system("cruciform_4to1"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=duration, imu_rate_hz=100.0, baro_rate_hz=25.0, truth_rate_hz=50.0,
                                 storage=storage))
    return path


def _expected(bag: Path) -> dict[str, list[int]]:
    """Exact header stamps (ns) per topic, from the bag."""
    raw = read_raw(bag, {"/imu/data": messages.IMU, "/baro": messages.FLUID_PRESSURE})
    return {topic: _decode(datas, msgtype)[0].tolist()
            for topic, msgtype, datas in (("/imu/data", messages.IMU, raw["/imu/data"][1]),
                                          ("/baro", messages.FLUID_PRESSURE, raw["/baro"][1]))}


def _play_with_probe(tmp_path: Path, bag: Path, *play_args: str, topics: tuple[str, ...] = ("/imu/data", "/baro"),
                     probe_types: tuple[str, ...] = ()) -> tuple[dict, subprocess.CompletedProcess[str]]:
    expected = sum(len(v) for v in _expected(bag).values())
    out = tmp_path / f"probe_{time.monotonic_ns()}.json"
    probe = start_probe(list(topics), out, expect=expected, timeout=60.0, types=probe_types)
    try:
        res = cli("play", str(bag), "--topics", "/imu/data", "/baro", "--wait-for-subscribers", "20", *play_args,
                  timeout=120)
        probe.wait(timeout=60)
    finally:
        if probe.poll() is None:
            probe.kill()
    assert res.returncode == 0, res.stderr
    return json.loads(out.read_text()), res


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_subscriber_receives_every_message_in_order_with_clock(tmp_path: Path, storage: str) -> None:
    bag = _bag(tmp_path / "bag", duration=3.0, storage=storage)
    got, res = _play_with_probe(tmp_path, bag)
    expected = _expected(bag)
    for topic, stamps in expected.items():
        received = [m["stamp_ns"] for m in got["messages"] if m["topic"] == topic]
        assert received == stamps, topic  # all of them, in order, header stamps untouched
    clock = got["clock"]
    assert len(clock) > 30  # at least every 1/100 s of wall time for 3 s, throttled per message time
    assert np.all(np.diff(clock) >= 0)  # /clock advances
    first = min(s[0] for s in expected.values())
    last = max(s[-1] for s in expected.values())
    assert clock[0] <= first and clock[-1] >= last - 20_000_000
    walls = [m["wall"] for m in got["messages"]]
    assert (walls[-1] - walls[0]) / ((last - first) * 1e-9) == pytest.approx(1.0, abs=0.15)  # recorded timing
    assert "played 377 messages" in res.stdout


def test_rate_10_takes_a_tenth_of_the_time_and_remaps(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", duration=8.0)
    got, res = _play_with_probe(tmp_path, bag, "--rate", "10", "--remap", "/imu/data:=/store/imu",
                                topics=("/store/imu", "/baro"), probe_types=("/store/imu:=sensor_msgs/msg/Imu",))
    expected = _expected(bag)
    imu = [m for m in got["messages"] if m["topic"] == "/store/imu"]
    assert [m["stamp_ns"] for m in imu] == expected["/imu/data"]
    walls = [m["wall"] for m in got["messages"]]
    span_bag = (max(expected["/imu/data"][-1], expected["/baro"][-1])
                - min(expected["/imu/data"][0], expected["/baro"][0])) * 1e-9
    ratio = (walls[-1] - walls[0]) / span_bag
    assert 0.05 < ratio < 0.2, ratio
    assert "rate 10" in res.stdout


def test_record_what_the_player_publishes(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", duration=3.0)
    out = tmp_path / "recorded"
    rec = cli_popen("record", "--out", str(out), "--topics", "/imu/data", "/baro", "--storage", "sqlite3")
    try:
        res = cli("play", str(bag), "--topics", "/imu/data", "/baro", "--wait-for-subscribers", "20")
        assert res.returncode == 0, res.stderr
        time.sleep(0.5)
        rec.send_signal(signal.SIGINT)
        stdout, stderr = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, stderr
    assert "/imu/data" in stdout and "wrote" in stdout
    a, b = read_imu_arrays(out), read_imu_arrays(bag)
    np.testing.assert_array_equal(a.t, b.t)  # every message, bytes unchanged (header stamps and values)
    np.testing.assert_array_equal(a.accel, b.accel)
    np.testing.assert_array_equal(read_baro_arrays(out).pressure_pa, read_baro_arrays(bag).pressure_pa)


def test_record_stops_after_duration_and_on_sigterm(tmp_path: Path) -> None:
    t0 = time.monotonic()
    res = cli("record", "--out", str(tmp_path / "r1"), "--topics", "/nothing", "--duration", "1.0")
    assert res.returncode == 0, res.stderr
    assert time.monotonic() - t0 < 15 and "no publisher was seen on ['/nothing']" in res.stdout
    assert (tmp_path / "r1" / "metadata.yaml").exists()
    rec = cli_popen("record", "--out", str(tmp_path / "r2"), "--topics", "/nothing")
    time.sleep(2.0)
    rec.send_signal(signal.SIGTERM)
    rec.communicate(timeout=30)
    assert rec.returncode == 0 and (tmp_path / "r2" / "metadata.yaml").exists()


def test_ctrl_c_stops_a_looping_player(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", duration=2.0)
    proc = cli_popen("play", str(bag), "--loop", "--wait-for-subscribers", "0")
    time.sleep(3.0)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted" in stderr
    assert time.monotonic() - t0 < 5.0


def test_player_class_in_process_stops_on_event(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", duration=2.0)
    code = (
        "import threading, time\n"
        "from parachute_ros.bag.player import BagPlayer, PlayOptions\n"
        f"p = BagPlayer({str(bag)!r}, PlayOptions(loop=True, rate=4.0, wait_for_subscribers_s=0, "
        "progress_interval_s=0))\n"
        "stop = threading.Event()\n"
        "th = threading.Thread(target=lambda: print(p.run(stop).loops, flush=True))\n"
        "th.start(); time.sleep(1.8); stop.set(); th.join(10)\n"
        "print('alive' if th.is_alive() else 'joined')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=ros_env(),
                         cwd=REPO)
    assert res.returncode == 0, res.stderr
    loops, state = res.stdout.split()
    assert state == "joined" and int(loops) >= 2  # 2 s bag at rate 4: about three loops in 1.8 s


def test_start_duration_topics_select_messages(tmp_path: Path) -> None:
    from parachute_ros.bag.errors import BagError
    from parachute_ros.bag.player import BagPlayer, PlayOptions, parse_remap

    bag = _bag(tmp_path / "bag", duration=4.0)
    stamps = _expected(bag)
    everything = BagPlayer(bag, PlayOptions(topics=["/imu/data", "/baro"]))
    assert len(everything.messages) == len(stamps["/imu/data"]) + len(stamps["/baro"])
    part = BagPlayer(bag, PlayOptions(start_s=1.0, duration_s=2.0, topics=["/imu/data"]))
    t0 = min(stamps["/baro"][0], stamps["/imu/data"][0])
    selected = [ns for ns in stamps["/imu/data"] if t0 + 1_000_000_000 <= ns < t0 + 3_000_000_000]
    assert [m[0] for m in part.messages] == selected and len(selected) == 200
    assert parse_remap(["/a:=/b"]) == {"/a": "/b"}
    with pytest.raises(BagError, match=r"--remap 'a:=b': both topic names must be absolute"):
        parse_remap(["a:=b"])
    with pytest.raises(BagError, match=r"no messages to play"):
        BagPlayer(bag, PlayOptions(start_s=100.0))


def test_publisher_qos_follows_the_recording() -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosReliability

    from parachute_ros.bag.messages import reliable_qos
    from parachute_ros.bag.qos import publisher_profile, to_bag_qos

    recorded = reliable_qos(depth=7)._replace(reliability=QosReliability.BEST_EFFORT,
                                              durability=QosDurability.TRANSIENT_LOCAL)
    p = publisher_profile([recorded], "std_msgs/msg/String", depth=1000)
    assert (p.reliability, p.durability, p.depth) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.TRANSIENT_LOCAL,
                                                      1000)
    assert publisher_profile([], "sensor_msgs/msg/Imu", depth=50).reliability == ReliabilityPolicy.BEST_EFFORT
    assert publisher_profile([], "nav_msgs/msg/Odometry", depth=50).reliability == ReliabilityPolicy.RELIABLE
    assert publisher_profile([recorded], "x/msg/Y", depth=5, reliability="reliable").reliability == \
        ReliabilityPolicy.RELIABLE
    back = to_bag_qos(publisher_profile([reliable_qos(depth=3)], "x/msg/Y", depth=1))
    assert back.reliability == QosReliability.RELIABLE and back.depth == 3


def test_record_refuses_unknown_types(tmp_path: Path) -> None:
    res = cli("record", "--out", str(tmp_path / "r"), "--topics", "/x", "--types", "/x:=my_pkg/msg/Custom")
    assert res.returncode == 1
    assert "type 'my_pkg/msg/Custom' of '/x' is not a ROS 2 Jazzy message type known to the typestore" in res.stderr


def test_play_waits_until_a_latched_ready_topic_says_true(tmp_path: Path) -> None:
    from nodes_harness import Listener
    from std_msgs.msg import Bool

    from parachute_ros.ros.runtime import latched

    bag = _bag(tmp_path / "bag", duration=1.0)
    out = tmp_path / "probe.json"
    consumer = Listener("fake_consumer")
    ready = consumer.node.create_publisher(Bool, "/fake_consumer/ready", latched())
    ready.publish(Bool(data=False))
    probe = start_probe(["/imu/data", "/baro"], out, expect=sum(len(v) for v in _expected(bag).values()),
                        timeout=60.0)
    try:
        player = cli_popen("play", str(bag), "--topics", "/imu/data", "/baro", "--wait-for-subscribers", "20",
                           "--ready-topics", "/fake_consumer/ready")
        consumer.wait_for(lambda: ready.get_subscription_count() > 0, 60, "the player watching the ready topic")
        time.sleep(3.0)  # the player sees the consumer not ready (it says so after 2 s)
        switched = time.monotonic()
        ready.publish(Bool(data=True))
        _, stderr = player.communicate(timeout=60)
        probe.wait(timeout=60)
    finally:
        if probe.poll() is None:
            probe.kill()
        consumer.close()
    assert player.returncode == 0, stderr
    assert "waiting for ['/fake_consumer/ready'] to be ready" in stderr and "consumers ready after" in stderr
    first = min(m["wall"] for m in json.loads(out.read_text())["messages"])
    assert first > switched  # nothing was published while the consumer was not ready
