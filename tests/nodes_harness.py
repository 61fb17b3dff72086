"""Harness of the node tests: node processes, an in-test rclpy listener/client, bag replay.

Isolation: ``ros_helpers.ros_env()`` (one random ROS_DOMAIN_ID per session, LOCALHOST discovery);
the in-test rclpy context uses the same environment. Node processes are started with
``sys.executable -m parachute_ros.ros.<node>``.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from ros_helpers import REPO, cli, ros_env

CONFIG = REPO / "config"


def use_test_domain() -> None:
    """Put the session's ROS_DOMAIN_ID / discovery range into this process's environment."""
    env = ros_env()
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        os.environ[key] = env[key]
    os.environ.pop("ROS_STATIC_PEERS", None)


@contextlib.contextmanager
def no_gc_pauses() -> Iterator[None]:
    """No garbage-collection pause in this process meanwhile (for a replay that must keep time).

    A full collection of the pytest process (the objects of every test before) took 0.87 s on a
    loaded 2-core machine: the replay stopped publishing for as long, a silence of all inputs
    that the node rightly reported, in a test that needed the IMU to go on.
    """
    gc.collect()
    gc.freeze()  # what exists now is never scanned again
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
        gc.unfreeze()


def estimator_node_in_process() -> Iterator[Any]:
    """A DescentEstimatorNode in this process on its own rclpy context (a fixture body)."""
    import rclpy

    from parachute_ros.ros.descent_estimator import DescentEstimatorNode

    use_test_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    n = DescentEstimatorNode(context=ctx)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=ctx)


class NodeProcess:
    """A node in its own process; output captured to ``log``."""

    def __init__(self, module: str, ros_args: Iterable[str], log: Path, *, argv0: list[str] | None = None) -> None:
        self.log = log
        self._fh = log.open("w")
        cmd = argv0 or [sys.executable, "-m", module]
        self.proc = subprocess.Popen([*cmd, "--ros-args", *ros_args], stdout=self._fh, stderr=subprocess.STDOUT,
                                     env=ros_env(), cwd=REPO, start_new_session=True)

    def text(self) -> str:
        if not self._fh.closed:
            self._fh.flush()
        return self.log.read_text()

    def wait_for_line(self, needle: str, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if needle in self.text():
                return
            if self.proc.poll() is not None:
                raise RuntimeError(f"node exited ({self.proc.returncode}):\n{self.text()}")
            time.sleep(0.05)
        raise TimeoutError(f"{needle!r} not in the node's output after {timeout} s:\n{self.text()}")

    def stop(self, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._fh.close()
        return self.proc.returncode


def estimator(log: Path, *extra: str, sim_time: bool = True, estimator_yaml: Path | None = None) -> NodeProcess:
    args = ["--params-file", str(estimator_yaml or CONFIG / "estimator.yaml"),
            "--params-file", str(CONFIG / "estimator_node.yaml"),
            "-p", f"use_sim_time:={'true' if sim_time else 'false'}", *extra]
    node = NodeProcess("parachute_ros.ros.descent_estimator", args, log)
    node.wait_for_line("outputs under")
    return node


def stability(log: Path, *extra: str) -> NodeProcess:
    node = NodeProcess("parachute_ros.ros.stability_margins",
                       ["--params-file", str(CONFIG / "stability.yaml"), *extra], log)
    node.wait_for_line("ground level")
    return node


def play(bag: Path, *args: str, topics: tuple[str, ...] = ("/imu/data", "/baro"),
         timeout: float = 180.0) -> subprocess.CompletedProcess[str]:
    res = cli("play", str(bag), "--topics", *topics, "--wait-for-subscribers", "20", "--quiet", *args,
              timeout=timeout)
    assert res.returncode == 0, res.stdout + res.stderr
    return res


class Listener:
    """rclpy node in this process: collects messages of topics, calls services, sets parameters."""

    def __init__(self, name: str = "test_listener") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        use_test_domain()
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.messages: dict[str, list[tuple[float, Any]]] = defaultdict(list)  # topic -> (wall, msg)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down while spinning
                if self._stop.is_set():
                    return
                raise

    def subscribe(self, topic: str, msg_type: Any, *, depth: int = 10000) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        def cb(msg: Any) -> None:
            with self._lock:
                self.messages[topic].append((time.monotonic(), msg))

        self.node.create_subscription(msg_type, topic, cb, QoSProfile(depth=depth,
                                                                      reliability=ReliabilityPolicy.RELIABLE))

    def get(self, topic: str) -> list[Any]:
        with self._lock:
            return [m for _, m in self.messages[topic]]

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.05)
        raise TimeoutError(f"timed out after {timeout} s waiting for {what}")

    def wait_for_publishers(self, topics: Iterable[str], timeout: float = 20.0) -> None:
        topics = list(topics)
        self.wait_for(lambda: all(self.node.count_publishers(t) > 0 for t in topics), timeout,
                      f"publishers on {topics}")
        time.sleep(0.5)  # let the reader side of the DDS match settle too

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0, *, attempt_s: float = 2.5) -> Any:
        """The service's response; the request is sent again every ``attempt_s`` until ``timeout``:
        a request sent as soon as wait_for_service returns can be lost while the server's response
        writer has not yet matched the client's reader (DDS discovery is per endpoint; seen once
        in a full run: get_parameters unanswered for 10 s). The services called here (get,
        describe, set parameters with the same values) are idempotent."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"service {name} not available")
            deadline = time.monotonic() + timeout
            while True:
                future = client.call_async(request)
                try:
                    self.wait_for(future.done, min(attempt_s, max(deadline - time.monotonic(), 0.05)),
                                  f"the response of {name}")
                    return future.result()
                except TimeoutError:
                    client.remove_pending_request(future)
                    if time.monotonic() >= deadline:
                        raise TimeoutError(f"timed out after {timeout} s waiting for the response of {name}") from None
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name: str, values: dict[str, Any]) -> list[Any]:
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return list(self.call(SetParameters, f"/{node_name}/set_parameters", req).results)

    def get_parameters(self, node_name: str, names: list[str]) -> dict[str, Any]:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        res = self.call(GetParameters, f"/{node_name}/get_parameters", GetParameters.Request(names=names))
        return {n: parameter_value_to_python(v) for n, v in zip(names, res.values, strict=True)}

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def wait_until_drained(lis: Listener, topic: str = "/estimate/odometry", timeout: float = 30.0) -> None:
    """Until no new message arrived on ``topic`` for a second (the node worked through its queue)."""
    previous, deadline = -1, time.monotonic() + timeout
    while time.monotonic() < deadline:
        time.sleep(1.0)
        n = len(lis.get(topic))
        if n == previous and n > 0:
            return
        previous = n


def statuses(diag_msgs: Iterable[Any], prefix: str) -> list[dict[str, Any]]:
    """DiagnosticStatus entries whose name starts with ``prefix``, as dicts (level int, values dict)."""
    out = []
    for m in diag_msgs:
        for st in m.status:
            if st.name.startswith(prefix):
                out.append({"level": st.level[0] if isinstance(st.level, bytes) else int(st.level),
                            "name": st.name, "message": st.message,
                            "values": {kv.key: kv.value for kv in st.values}})
    return out


def stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def stability_cli_json(altitude_m: float, *args: str) -> dict[str, Any]:
    res = cli("stability", "--json", "--altitude", repr(altitude_m), *args, timeout=60)
    assert res.returncode == 0, res.stderr
    return dict(json.loads(res.stdout))
