"""Benchmark: the live ``descent_estimator`` node at 400 Hz IMU + 50 Hz baro for 60 s.

    .venv/bin/python benchmarks/bench_live.py [--duration 60] [--rate 1] [--smoke]

A synthetic bag (``make-bag``, default system, consumer sensors) is played by
``parachute-ros play`` (own process, /clock) into ``descent_estimator`` (own process, shipped
estimator.yaml + estimator_node.yaml, sim time). This process subscribes to the inputs and to
``/estimate/odometry`` and pairs each estimate with its input sample by header stamp (the node
stamps an estimate with the stamp of the sample that produced it). Printed:

* inputs published, estimates received, samples the node refused or shed (its diagnostics) and
  the samples without an estimate (target: none dropped);
* latency from the sample's publication by the player to the estimate's publication by the node
  (rmw ``source_timestamp`` of both messages, same host clock): p50 / p99 / max (target p99 <=
  5 ms); this includes the DDS hop into the node and its queue, so it bounds the node's own
  "receipt to publication" time, which its diagnostics report as mean / max;
* CPU use of the node process (psutil, user + system over the playback, and the peak 1 s
  sample), in % of one core.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
PY = [sys.executable, "-m"]


class Listener:
    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import FluidPressure, Imu

        rclpy.init()
        self.node = rclpy.create_node("bench_live_listener")
        self.inputs: dict[int, int] = {}  # stamp ns -> source_timestamp ns
        self.outputs: dict[int, int] = {}
        self.n_in = self.n_out = 0
        self.diag: dict[str, str] = {}
        self.lock = threading.Lock()
        be = QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT)
        rel = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Imu, "/imu/data", self._on_input, be)
        self.node.create_subscription(FluidPressure, "/baro", self._on_input, be)
        self.node.create_subscription(Odometry, "/estimate/odometry", self._on_output, rel)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, rel)
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    @staticmethod
    def _key(msg: Any) -> int:
        return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

    def _on_input(self, msg: Any, info: Any) -> None:
        with self.lock:
            self.n_in += 1
            # first message per stamp: an IMU and a barometer sample on one stamp are published IMU
            # first and processed IMU first, so the first estimate of a stamp is the IMU's
            self.inputs.setdefault(self._key(msg), int(info["source_timestamp"]))

    def _on_output(self, msg: Any, info: Any) -> None:
        with self.lock:
            self.n_out += 1
            self.outputs.setdefault(self._key(msg), int(info["source_timestamp"]))

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            if st.name.startswith("descent_estimator: Filter"):
                self.diag = {kv.key: kv.value for kv in st.values}

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="bag length, s")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    ap.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="extra node parameter, e.g. node.output_rate_hz:=50 (repeatable)")
    ap.add_argument("--profile", type=Path, help="run the node under cProfile, stats to this file"
                    " (a summary is printed)")
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.duration = min(args.duration, 3.0)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(101, 200)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    work = Path(tempfile.mkdtemp(prefix="bench_live_"))
    bag = work / "bag"
    subprocess.run([*PY, "parachute_ros.cli.main", "make-bag", "--out", str(bag), "--duration",
                    str(args.duration), "--altitude", "2000", "--imu-rate", "400",
                    "--baro-rate", "50"], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    cfg = ROOT / "config"
    prof = ["cProfile", "-o", str(args.profile), "-m"] if args.profile else []
    extra = [a for p in args.param for a in ("-p", p)]
    node_log = (work / "node.log").open("w")
    node = subprocess.Popen([*PY, *prof, "parachute_ros.ros.descent_estimator", "--ros-args",
                             "--params-file", str(cfg / "estimator.yaml"), "--params-file",
                             str(cfg / "estimator_node.yaml"), "-p", "use_sim_time:=true",
                             *extra], cwd=ROOT, stdout=node_log, stderr=subprocess.STDOUT)
    listener = Listener()
    proc = psutil.Process(node.pid)
    try:
        # node start-up (imports, numba cache load) and DDS discovery: its first diagnostics
        deadline = time.monotonic() + 60.0
        while not listener.diag and node.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)
        cpu0, t0 = proc.cpu_times(), time.monotonic()
        play = subprocess.Popen([*PY, "parachute_ros.cli.main", "play", str(bag), "--rate",
                                 str(args.rate), "--topics", "/imu/data", "/baro",
                                 "--wait-for-subscribers", "10", "--quiet"], cwd=ROOT)
        peak, last = 0.0, (proc.cpu_times(), time.monotonic())
        while play.poll() is None:
            time.sleep(1.0)
            now = (proc.cpu_times(), time.monotonic())
            used = (now[0].user + now[0].system) - (last[0].user + last[0].system)
            peak = max(peak, 100.0 * used / (now[1] - last[1]))
            last = now
        cpu1, t1 = proc.cpu_times(), time.monotonic()
        node_died = node.poll() is not None
        time.sleep(3.0)  # drain; one more diagnostics period
        node_cpu = 100.0 * ((cpu1.user + cpu1.system) - (cpu0.user + cpu0.system)) / (t1 - t0)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
    with listener.lock:
        inputs, outputs = dict(listener.inputs), dict(listener.outputs)
        n_in, n_out, diag = listener.n_in, listener.n_out, dict(listener.diag)
    listener.close()
    paired = [outputs[k] - inputs[k] for k in outputs if k in inputs]
    lat = np.array(paired, dtype=float) * 1e-6  # ms
    missing = [k for k in inputs if k not in outputs]
    refused = {k: v for k, v in diag.items() if k.startswith("node_rejected.") and v != "0"}
    print(f"bag: {args.duration:g} s, 400 Hz IMU + 50 Hz baro, played at rate {args.rate:g};"
          f" node: shipped estimator.yaml + estimator_node.yaml (backend compiled)"
          f"{' + ' + ' '.join(args.param) if args.param else ''}"
          f"{' under cProfile' if args.profile else ''}")
    print(f"inputs seen by the listener {n_in}, estimates {n_out} ({len(paired)} paired by stamp),"
          f" inputs without an estimate {len(missing)}")
    print(f"node diagnostics: late barometer samples fused at the filter time"
          f" {diag.get('late_baro.fused', '?')} (worst {diag.get('late_baro.worst_lateness_ms', '?')} ms;"
          " their estimate carries the filter time's stamp, so they count as inputs without an"
          " estimate here); ordering " + diag.get("ordering", "?"))
    print(f"node diagnostics: refused/shed {refused or 'none'}; latency receipt->publication"
          f" mean {diag.get('latency mean (ms)', '?')} ms, max {diag.get('latency max (ms)', '?')}"
          f" ms")
    if lat.size:
        print(f"latency player publication -> estimate publication: p50 {np.percentile(lat, 50):.2f}"
              f" ms, p99 {np.percentile(lat, 99):.2f} ms, max {lat.max():.2f} ms"
              f" (target p99 <= 5 ms: {'met' if np.percentile(lat, 99) <= 5.0 else 'NOT met'})")
    if node.returncode != 0 or node_died:
        tail = (work / "node.log").read_text().splitlines()[-15:]
        print(f"node exit status {node.returncode}" + (" (it had died during the playback)" if node_died else "")
              + "; end of its log:\n  " + "\n  ".join(tail))
    print(f"node CPU: {node_cpu:.1f} % of one core on average over the playback, peak 1 s sample"
          f" {peak:.1f} %; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    if missing:
        first = sorted(missing)[:5]
        print(f"first stamps without an estimate (s): {[round(k * 1e-9, 4) for k in first]}"
              " (before initialisation or gated)")
    if args.profile and args.profile.is_file():
        import pstats

        print("cProfile of the node (tottime order):")
        pstats.Stats(str(args.profile)).sort_stats("tottime").print_stats(18)
    return 1 if node_died or n_out == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
