"""The live Foxglove dashboard (``foxglove_server``, ``up --foxglove``) over the Foxglove WebSocket
protocol: what a client receives is what descent_estimator published, value for value."""

from __future__ import annotations

import json
import re
import struct
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from estimator_data import make_drop
from nodes_harness import NodeProcess, estimator, stamp_ns

from parachute_ros.core.estimation import EstimatorConfig

pytestmark = [pytest.mark.ros, pytest.mark.slow]
websockets_sync = pytest.importorskip("websockets.sync.client")
pytest.importorskip("foxglove")
SUBPROTOCOL = "foxglove.sdk.v1"  # the successor of foxglove.websocket.v1 (same operations and frames)
WATCHED = ("/estimate", "/estimate/odometry", "/imu/data", "/stability/report")


class FoxgloveClient:
    """A minimal Foxglove WebSocket client: subscribes to channels by topic, keeps the messages."""

    def __init__(self, url: str, topics: tuple[str, ...]) -> None:
        self._connection = websockets_sync.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=20)
        self.ws = self._connection.__enter__()
        assert self.ws.subprotocol == SUBPROTOCOL
        self.channels: dict[int, dict[str, Any]] = {}
        self.server_info: dict[str, Any] = {}
        self.by_sub: dict[int, str] = {}
        self.messages: dict[str, list[tuple[int, dict[str, Any]]]] = {t: [] for t in topics}
        self.topics = topics
        self._stop = threading.Event()
        deadline = time.monotonic() + 20
        while not set(topics) <= {c["topic"] for c in self.channels.values()}:
            assert time.monotonic() < deadline, f"channels advertised: {self.channels}"
            self._handle(self.ws.recv(timeout=20))
        subs = [{"id": i, "channelId": cid} for i, (cid, c) in enumerate(self.channels.items())
                if c["topic"] in topics]
        for s in subs:
            self.by_sub[s["id"]] = self.channels[s["channelId"]]["topic"]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                for c in msg["channels"]:
                    self.channels[c["id"]] = c
            return
        if frame[0] == 0x01:  # MessageData: opcode, uint32 subscription id, uint64 log time, payload
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            self.messages[self.by_sub[sub]].append((log_time, json.loads(frame[13:])))

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._handle(self.ws.recv(timeout=0.2))
            except TimeoutError:
                continue
            except Exception:
                return

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._connection.__exit__(None, None, None)


def _ns(stamp: dict[str, int]) -> int:
    return stamp["sec"] * 1_000_000_000 + stamp["nsec"]


def test_a_foxglove_client_receives_the_estimates_the_node_published(tmp_path: Path) -> None:
    from nav_msgs.msg import Odometry
    from parachute_ros_interfaces.msg import DescentEstimate
    from reliability_harness import Feeder

    d = make_drop("default", duration_s=4.0, imu_rate_hz=100.0)
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    feeder = Feeder()
    feeder.subscribe("/estimate", DescentEstimate)
    feeder.subscribe("/estimate/odometry", Odometry)
    fox = NodeProcess("parachute_ros.ros.foxglove_server", ["-p", "port:=0"], tmp_path / "foxglove.log")
    node = estimator(tmp_path / "estimator.log", sim_time=False, estimator_yaml=cfg)
    client = None
    try:
        fox.wait_for_line("Foxglove WebSocket server on", timeout=60)
        port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", fox.text()).group(1))  # type: ignore[union-attr]
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", WATCHED)
        feeder.wait_for_node()
        feeder.wait_for(lambda: feeder.node.count_subscribers("/estimate") >= 2, 20, "the dashboard")
        time.sleep(3.0)  # the graph lists the server's subscription before the node's publisher has
        # matched it (1.0 s was short once: 14 estimates went out before the match)
        feeder.replay(d.samples, rate=1.0, clock=False)
        feeder.settle()
        time.sleep(1.0)
    finally:
        if client is not None:
            client.close()
        codes = (node.stop(), fox.stop())
        feeder.close()
    assert codes == (0, 0), fox.text() + node.text()
    assert client.server_info["name"] == "parachute_ros"
    schemas = {c["topic"]: c["schemaName"] for c in client.channels.values()}
    assert schemas["/estimate/odometry"] == "nav_msgs/msg/Odometry"
    assert schemas["/baro"] == "sensor_msgs/msg/FluidPressure"
    fields = ("altitude", "altitude_sigma", "pitch", "pitch_sigma", "descent_rate", "angle_of_attack")
    published = {stamp_ns(m): tuple(getattr(m, f) for f in fields) for m in feeder.get("/estimate")}
    served = client.messages["/estimate"]
    # Everything from the first served estimate on, none dropped: only the first few may go
    # out before DDS has matched the node's publisher with the server's fresh subscription
    # (the graph lists a subscription before the publisher has matched it).
    stamps = sorted(published)
    assert len(stamps) >= 100 and served, (len(served), len(stamps))
    lost = stamps.index(served[0][0])
    assert lost <= 5 and [t for t, _ in served] == stamps[lost:], (lost, len(served), len(stamps))
    for log_time, m in served:
        assert log_time == _ns(m["header"]["stamp"])
        assert published[log_time] == tuple(m[f] for f in fields)  # bit for bit
    odom = {stamp_ns(m): m.pose.pose.position.z for m in feeder.get("/estimate/odometry")}
    served_odom = client.messages["/estimate/odometry"]
    assert 50 <= len(served_odom) < len(odom)  # throttled to fast_topics_rate_hz (50 Hz)
    assert all(odom[t] == m["pose"]["pose"]["position"]["z"] for t, m in served_odom)
    assert client.messages["/imu/data"], "the sensor input is served"
