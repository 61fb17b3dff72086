"""Soak: a long 400 Hz IMU + 50 Hz baro drop bag played fast into ``descent_estimator`` (issue 8).

    .venv/bin/python benchmarks/bench_soak.py [--minutes 10] [--rate 10] [--imu-hz 400] [--baro-hz 50] [--smoke]

Generates the bag (cached under ``--workdir``), starts the node (own process, ``use_sim_time``) and
the player (``parachute-ros play --rate R``) on a random ROS_DOMAIN_ID with LOCALHOST discovery,
and samples once a second (wall): the node's resident memory (psutil) and, from its
``/diagnostics``, the internal queues (samples held by the stamp-order merger, the input backlog,
the topic monitors' windows) and the counts (samples processed, messages lost before the node,
shed for overload, resets, exceptions). Every estimate received is checked to be finite. Prints
the time series and a summary; the exit status is 1 if a limit is broken (RSS growth after the
warm-up above ``--rss-limit-mb``, an exception, a non-finite estimate, a message not accounted for).
"""

from __future__ import annotations

import argparse
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
TOPICS = {"imu": "/imu/data", "baro": "/baro"}


@dataclass
class Figures:
    wall_s: float = 0.0
    bag_s: float = 0.0
    published: dict[str, int] = field(default_factory=dict)  # messages in the bag, per stream
    rss_mb: list[tuple[float, float]] = field(default_factory=list)  # (wall s since start, MB)
    diag: list[tuple[float, dict[str, str]]] = field(default_factory=list)  # (wall s, filter status values)
    topic_window: list[tuple[float, int]] = field(default_factory=list)  # (wall s, events in the IMU window)
    estimates: int = 0
    non_finite: int = 0
    exit_code: int | None = None
    player_code: int | None = None
    warmup_s: float = 0.0
    player_output: str = ""

    def final(self) -> dict[str, str]:
        return self.diag[-1][1] if self.diag else {}

    def value(self, key: str, values: dict[str, str] | None = None) -> float:
        v = (self.final() if values is None else values).get(key)
        return float(v) if v is not None else 0.0

    def accounted(self, stream: str) -> int:
        """Messages the node saw or counted as lost: samples + every node-level refusal."""
        f = self.final()
        refused = sum(int(v) for k, v in f.items() if k.startswith(f"node_rejected.{stream}."))
        missed_at_start = max(0, int(self.value(f"intake.{stream}.first_sequence_number")) - 1)
        return int(self.value(f"samples.{stream}")) + refused + missed_at_start

    def rss_after_warmup(self) -> tuple[float, float, float, float]:
        """(start, end, peak, growth) in MB after the warm-up."""
        after = [mb for t, mb in self.rss_mb if t >= self.warmup_s] or [mb for _, mb in self.rss_mb]
        start, end, peak = after[0], after[-1], max(after)
        return start, end, peak, max(end, peak) - start

    def series(self, key: str) -> list[float]:
        return [self.value(key, v) for _, v in self.diag]


def soak_bag(workdir: Path, *, minutes: float, imu_hz: float, baro_hz: float) -> Path:
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.sensors.models import load_sensor_profile

    path = workdir / f"soak_{minutes:g}min_{imu_hz:g}_{baro_hz:g}"
    if not (path / "metadata.yaml").is_file():
        # released high enough not to reach the ground: about 9 m/s over the whole duration
        make_drop_bag(load_system("default"), load_sensor_profile("consumer"), path,
                      DropBagOptions(duration_s=60.0 * minutes, altitude_m=1000.0 + 12.0 * 60.0 * minutes,
                                     imu_rate_hz=imu_hz, baro_rate_hz=baro_hz, truth_rate_hz=baro_hz, force=True))
    return path


def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_STATIC_PEERS", None)
    return env


class Monitor:
    """rclpy node in this process: /diagnostics (filter and imu topic status) and the estimates."""

    def __init__(self, figures: Figures, t0: float) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.f, self.t0 = figures, t0
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = rclpy.create_node("soak_monitor", context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos)
        self.node.create_subscription(Odometry, "/estimate/odometry", self._on_odom, qos)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.latest: dict[str, str] = {}
        self.window = 0
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self._stop.is_set():
                    return
                raise

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            if st.name.endswith("Filter diagnostic updater"):
                self.latest = {kv.key: kv.value for kv in st.values}
            elif st.name.endswith("imu/data topic status"):
                self.window = int(next((kv.value for kv in st.values if kv.key == "Events in window"), "0"))

    def _on_odom(self, m: Any) -> None:
        self.f.estimates += 1
        p, tw = m.pose.pose, m.twist.twist
        if not all(math.isfinite(v) for v in (p.position.z, p.orientation.y, p.orientation.w, tw.linear.x,
                                              tw.linear.z, tw.angular.y, *m.pose.covariance)):
            self.f.non_finite += 1

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def run_soak(bag: Path, *, rate: float, warmup_s: float = 10.0, node_args: tuple[str, ...] = (),
             log: Path | None = None, verbose: bool = True) -> Figures:
    import psutil

    from parachute_ros.bag.reader import bag_topics

    domain = random.SystemRandom().randint(101, 200)  # outside the tests' 1..100
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update({k: _env(domain)[k] for k in saved})  # for the monitor's rclpy context
    counts = bag_topics(bag)
    f = Figures(warmup_s=warmup_s, published={k: counts[t][1] for k, t in TOPICS.items()})
    env = _env(domain)
    log_fh = (log or Path(tempfile.mkstemp(suffix=".log")[1])).open("w")
    node = subprocess.Popen([sys.executable, "-m", "parachute_ros.ros.descent_estimator", "--ros-args",
                             "-p", "use_sim_time:=true", *node_args], stdout=log_fh, stderr=subprocess.STDOUT,
                            env=env, cwd=REPO, start_new_session=True)
    t0 = time.monotonic()
    mon = Monitor(f, t0)
    proc = psutil.Process(node.pid)
    player = None
    try:
        player = subprocess.Popen([sys.executable, "-m", "parachute_ros.cli.main", "play", str(bag), "--rate",
                                   repr(rate), "--topics", *TOPICS.values(), "--wait-for-subscribers", "30",
                                   "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  env=env, cwd=REPO)
        started = None
        while True:
            time.sleep(1.0)
            now = time.monotonic() - t0
            if node.poll() is not None:
                break
            f.rss_mb.append((now, proc.memory_info().rss / 2**20))
            if mon.latest:
                f.diag.append((now, dict(mon.latest)))
                f.topic_window.append((now, mon.window))
                if started is None and float(mon.latest.get("samples.imu", "0")) > 0:
                    started = now
                    f.warmup_s = now + warmup_s  # warm-up counted from the first sample
            if verbose and f.diag:
                v = f.diag[-1][1]
                print(f"{now:6.1f} s  RSS {f.rss_mb[-1][1]:7.1f} MB  samples imu {v.get('samples.imu', '0'):>7} "
                      f"baro {v.get('samples.baro', '0'):>6}  lost imu {v.get('intake.imu.lost_before_node', '0'):>7}"
                      f"  shed {v.get('intake.imu.overload_shed', '0'):>6}"
                      f"  held {v.get('ordering: held samples now', '-'):>5}"
                      f"  backlog {float(v.get('intake.imu.backlog_ms', '0')):7.1f} ms", flush=True)
            if player.poll() is not None:
                # the player is done: wait until the node has drained its queue (counts stop changing)
                done = f.accounted("imu") + f.accounted("baro")
                if f.diag and done >= f.published["imu"] + f.published["baro"]:
                    break
                if now - (started or 0.0) > 3600 or (len(f.diag) > 15 and f.diag[-1][1] == f.diag[-15][1]):
                    break  # nothing changed for 15 s: the node is idle
        f.wall_s = time.monotonic() - t0
        f.player_code = player.wait(timeout=30) if player else None
        if player.stdout is not None:
            f.player_output = player.stdout.read().strip()
    finally:
        if player is not None and player.poll() is None:
            player.send_signal(signal.SIGINT)
            player.wait(timeout=30)
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
            try:
                node.wait(timeout=20)
            except subprocess.TimeoutExpired:
                node.kill()
                node.wait()
        f.exit_code = node.returncode
        mon.close()
        log_fh.close()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return f


def report(f: Figures, *, rate: float) -> list[str]:
    start, end, peak, growth = f.rss_after_warmup()
    held = f.series("ordering: held samples now")
    backlog = f.series("intake.imu.backlog_ms")
    lines = [
        f"bag: {f.published['imu']} IMU + {f.published['baro']} baro messages, played at {rate:g}x "
        f"in {f.wall_s:.1f} s wall; player: {f.player_output.splitlines()[-1] if f.player_output else '?'}",
        f"RSS after warm-up (from {f.warmup_s:.0f} s): start {start:.1f} MB, end {end:.1f} MB, peak {peak:.1f} MB, "
        f"growth {growth:+.1f} MB (whole run: first {f.rss_mb[0][1]:.1f} MB, "
        f"peak {max(m for _, m in f.rss_mb):.1f} MB)",
        f"samples processed by the filter: imu {f.value('samples.imu'):.0f}, baro {f.value('samples.baro'):.0f}",
        f"lost before the node (DDS queue overwritten): imu {f.value('intake.imu.lost_before_node'):.0f}, "
        f"baro {f.value('intake.baro.lost_before_node'):.0f}; shed for overload: imu "
        f"{f.value('intake.imu.overload_shed'):.0f}",
        f"accounted for: imu {f.accounted('imu')} / {f.published['imu']}, baro {f.accounted('baro')} / "
        f"{f.published['baro']} (missed before the first message received: imu "
        f"{max(0, f.value('intake.imu.first_sequence_number') - 1):.0f}, baro "
        f"{max(0, f.value('intake.baro.first_sequence_number') - 1):.0f})",
        f"merger held samples: max {max(held, default=0):.0f}, last {held[-1] if held else 0:.0f}; "
        f"input backlog: max {max(backlog, default=0):.0f} ms; IMU monitor window: max "
        f"{max((w for _, w in f.topic_window), default=0)} events",
        f"estimates published {f.value('published estimates'):.0f} (received here {f.estimates}, non-finite "
        f"{f.non_finite}); withheld non-finite {f.value('withheld non-finite estimates'):.0f}; resets "
        f"{f.value('resets'):.0f}; exceptions "
        f"{sum(int(v) for k, v in f.final().items() if '.exception_' in k)}; node exit {f.exit_code}",
    ]
    return lines


def problems(f: Figures, *, rss_limit_mb: float) -> list[str]:
    out = []
    if f.rss_after_warmup()[3] > rss_limit_mb:
        out.append(f"RSS grew {f.rss_after_warmup()[3]:.1f} MB after the warm-up (limit {rss_limit_mb:g})")
    if any(".exception_" in k for k in f.final()):
        out.append("exceptions counted")
    if f.non_finite or f.value("withheld non-finite estimates"):
        out.append("non-finite estimates")
    for s in ("imu", "baro"):
        if f.accounted(s) != f.published[s]:
            out.append(f"{s}: {f.accounted(s)} messages accounted for, {f.published[s]} published")
    if f.exit_code != 0:
        out.append(f"node exit status {f.exit_code}")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="bag length, min (default 10)")
    ap.add_argument("--rate", type=float, default=10.0, help="playback rate (default 10)")
    ap.add_argument("--imu-hz", type=float, default=400.0)
    ap.add_argument("--baro-hz", type=float, default=50.0)
    ap.add_argument("--warmup", type=float, default=10.0, help="wall s after the first sample (default 10)")
    ap.add_argument("--rss-limit-mb", type=float, default=10.0)
    ap.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "parachute_ros_soak"))
    ap.add_argument("--param", action="append", default=[], metavar="name:=value", help="node parameter")
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:  # a fresh work dir: the cached long bag is not reused
        args.minutes, args.warmup, args.rate = min(args.minutes, 0.2), min(args.warmup, 2.0), 1.0
        args.rss_limit_mb = math.inf  # too short for a growth figure; the other checks hold
        args.workdir = tempfile.mkdtemp(prefix="parachute_ros_soak_smoke_")
    sys.path.insert(0, str(REPO))
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    t = time.monotonic()
    bag = soak_bag(work, minutes=args.minutes, imu_hz=args.imu_hz, baro_hz=args.baro_hz)
    print(f"bag {bag} ready in {time.monotonic() - t:.1f} s", flush=True)
    node_args = tuple(a for p in args.param for a in ("-p", p))
    f = run_soak(bag, rate=args.rate, warmup_s=args.warmup, node_args=node_args, log=work / "node.log")
    print()
    for line in report(f, rate=args.rate):
        print(line)
    bad = problems(f, rss_limit_mb=args.rss_limit_mb)
    for p in bad:
        print(f"PROBLEM: {p}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
