"""Publish a bag over ROS 2: raw CDR at the recorded timing scaled by ``rate``, plus ``/clock``.

:class:`BagPlayer` is usable in-process (pass your own node, run it in a thread, stop it with
an Event) or through ``parachute-ros play``. Behaviour:

* messages are published as the stored serialized bytes (``Publisher.publish(bytes)``, no
  re-serialization); message header stamps are untouched;
* bag receive time t is published at wall time ``w0 + (t - t_start) / rate``;
* ``/clock`` (rosgraph_msgs/Clock) carries the bag time: before the first message, at least
  every ``1 / clock_hz`` s of wall time (also during gaps) and at the end, so nodes with
  ``use_sim_time`` follow the bag; with ``loop`` it jumps back at each restart;
* publisher QoS: the recorded ``offered_qos_profiles`` when present, else sensor-data
  (best effort) for ``sensor_msgs/*`` and reliable otherwise; the history depth is at least
  ``queue_depth`` so fast replays do not overwrite queued samples;
* before starting it waits up to ``wait_for_subscribers_s`` until every played topic has a
  subscriber and every latched ``*/ready`` topic (:mod:`.readiness`; ``ready_topics``, default:
  all of them in the graph after ``READY_DISCOVERY_S`` of discovery) says true; while one says
  false (a consumer getting ready, e.g. compiling) it waits up to ``ready_timeout_s``; at the
  timeout it reports what it waited for and starts anyway;
* it prints a progress line every ``progress_interval_s`` of wall time; after the last message it
  waits (bounded) until reliable subscribers acknowledged everything.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from parachute_ros.bag.errors import BagError
from parachute_ros.bag.reader import open_bag

READY_DISCOVERY_S = 1.0  # s of graph discovery before an unnamed (auto) set of ready topics is trusted


@dataclass(frozen=True, kw_only=True)
class PlayOptions:
    rate: float = 1.0  # playback speed factor (2 = twice as fast)
    start_s: float = 0.0  # s of bag time to skip from the bag start
    duration_s: float | None = None  # s of bag time to play (None: to the end)
    loop: bool = False
    topics: Sequence[str] | None = None  # None: all topics
    remap: dict[str, str] = field(default_factory=dict)  # bag topic -> published topic
    wait_for_subscribers_s: float = 5.0  # 0: do not wait
    ready_topics: Sequence[str] | None = None  # latched Bool ready topics; None: every */ready in the graph
    ready_timeout_s: float = 300.0  # s to wait while a ready topic says false (0: ignore ready topics)
    clock: bool = True
    clock_hz: float = 100.0  # /clock publications per second of wall time (at least)
    queue_depth: int = 1000
    reliability: str = "recorded"  # recorded | reliable | best_effort
    progress_interval_s: float = 1.0  # 0: silent
    linger_s: float = 0.5  # s of wall time publishers stay up after the last message, so that
    # best-effort subscribers (no acknowledgements to wait for) still receive the final samples


@dataclass
class PlayStats:
    messages: int = 0
    loops: int = 0
    wall_s: float = 0.0  # wall time from the first to the last published message
    bag_s: float = 0.0  # bag time covered per loop
    per_topic: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False


@dataclass(frozen=True)
class _Topic:
    name: str  # in the bag
    published: str  # after remapping
    msgtype: str
    qos: list[Any]


def parse_remap(items: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items:
        if ":=" not in item:
            raise BagError(f"--remap {item!r}: expected from:=to, e.g. /imu/data:=/store/imu")
        src, dst = item.split(":=", 1)
        if not src.startswith("/") or not dst.startswith("/"):
            raise BagError(f"--remap {item!r}: both topic names must be absolute (start with /)")
        out[src] = dst
    return out


class BagPlayer:
    def __init__(self, path: str | Path, options: PlayOptions | None = None, *, node: Any = None,
                 out: TextIO | None = None) -> None:
        self.options = options or PlayOptions()
        if not self.options.rate > 0.0:
            raise BagError(f"play: rate must be > 0, got {self.options.rate!r}")
        self.path = Path(path)
        self.out = out if out is not None else sys.stderr
        self._node = node
        self.topics: list[_Topic] = []
        self.messages: list[tuple[int, int, bytes]] = []  # (receive ns, topic index, data)
        self._load()

    # ---- loading ------------------------------------------------------------------------
    def _load(self) -> None:
        opts = self.options
        with open_bag(self.path) as reader:
            conns = reader.connections
            available = sorted({c.topic for c in conns})
            wanted = list(opts.topics) if opts.topics else available
            for topic in wanted:
                if topic not in available:
                    raise BagError(f"bag {str(self.path)!r}: no topic {topic!r}; topics in the bag: {available}")
            for src in opts.remap:
                if src not in wanted:
                    raise BagError(f"--remap {src}: topic {src!r} is not played; played topics: {wanted}")
            index = {}
            for c in conns:
                if c.topic in wanted and c.topic not in index:
                    index[c.topic] = len(self.topics)
                    qos = list(getattr(c.ext, "offered_qos_profiles", []) or [])
                    self.topics.append(_Topic(c.topic, opts.remap.get(c.topic, c.topic), c.msgtype, qos))
            selected = [c for c in conns if c.topic in wanted]
            if reader.message_count == 0:
                raise BagError(f"bag {str(self.path)!r}: contains no messages")
            start = reader.start_time + round(opts.start_s * 1e9)
            stop = None if opts.duration_s is None else start + round(opts.duration_s * 1e9)
            try:
                for conn, ns, data in reader.messages(connections=selected, start=start, stop=stop):
                    self.messages.append((ns, index[conn.topic], bytes(data)))
            except Exception as err:  # rosbags raises many types on corrupt storage
                raise BagError(f"bag {str(self.path)!r}: corrupt or truncated while reading "
                               f"({type(err).__name__}: {err})") from err
        self.messages.sort(key=lambda m: m[0])
        if not self.messages:
            raise BagError(f"bag {str(self.path)!r}: no messages to play in the selected time range and topics")

    # ---- playing ------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None) -> PlayStats:
        """Publish the messages (blocks); returns statistics. Ctrl-C propagates after cleanup."""
        import rclpy
        from rclpy.duration import Duration
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from rclpy.utilities import ok as rclpy_ok

        from parachute_ros.bag.qos import message_class, publisher_profile

        stop = stop or threading.Event()
        own_node = self._node is None
        inited = False
        if own_node and not rclpy_ok():
            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # never parse sys.argv
            inited = True
        node = self._node or rclpy.create_node("parachute_bag_player")
        stats = PlayStats(per_topic={t.published: 0 for t in self.topics})
        publishers = []
        try:
            for t in self.topics:
                try:
                    cls = message_class(t.msgtype)
                except (ImportError, AttributeError, ValueError) as err:
                    raise BagError(f"cannot play {t.name!r}: message type {t.msgtype!r} is not available in this "
                                   f"ROS installation ({err})") from err
                qos = publisher_profile(t.qos, t.msgtype, depth=self.options.queue_depth,
                                        reliability=self.options.reliability)
                publishers.append(node.create_publisher(cls, t.published, qos))
            clock_pub = None
            if self.options.clock:
                from rosgraph_msgs.msg import Clock

                clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # type: ignore[no-untyped-call]
                clock_pub = node.create_publisher(Clock, "/clock", clock_qos)
            self._wait_for_subscribers(publishers, node, stop)
            while not stop.is_set():
                self._play_once(publishers, clock_pub, stop, stats)
                stats.loops += 1
                if not self.options.loop:
                    break
            for pub in publishers:
                if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                    pub.wait_for_all_acked(Duration(seconds=2.0))
            if self.options.linger_s > 0 and not stop.is_set():
                stop.wait(self.options.linger_s)
        except KeyboardInterrupt:
            stats.interrupted = True
            raise
        finally:
            stats.interrupted = stats.interrupted or stop.is_set()
            for pub in publishers:
                node.destroy_publisher(pub)
            if own_node:
                node.destroy_node()
            if inited and rclpy_ok():
                rclpy.shutdown()
        return stats

    def _wait_for_subscribers(self, publishers: list[Any], node: Any, stop: threading.Event) -> None:
        from parachute_ros.bag.readiness import ReadyWatch

        o = self.options
        timeout = o.wait_for_subscribers_s
        if timeout <= 0:
            return
        watch = ReadyWatch(node, o.ready_topics) if o.ready_timeout_s > 0 else None
        t0 = time.monotonic()
        deadline = t0 + timeout
        told = False
        try:
            while time.monotonic() < deadline and not stop.is_set():
                values = watch.poll() if watch is not None else {}
                if False in values.values():  # a consumer is getting ready: wait for it longer
                    deadline = max(deadline, t0 + o.ready_timeout_s)
                    if not told and time.monotonic() - t0 > 2.0:
                        self._say(f"waiting for {[t for t, v in values.items() if v is False]} to be ready")
                        told = True
                discovering = watch is not None and watch.auto and time.monotonic() - t0 < READY_DISCOVERY_S
                if all(p.get_subscription_count() > 0 for p in publishers) and all(values.values()) and not discovering:
                    if told:
                        self._say(f"consumers ready after {time.monotonic() - t0:.1f} s")
                    return
                stop.wait(0.05)
            missing = [t.published for t, p in zip(self.topics, publishers, strict=True)
                       if p.get_subscription_count() == 0]
            if missing and not stop.is_set():
                self._say(f"no subscriber after {time.monotonic() - t0:.0f} s on {missing}; starting anyway")
            if watch is not None and watch.waiting_for() and not stop.is_set():
                self._say(f"{watch.waiting_for()} not ready after {time.monotonic() - t0:.0f} s; starting anyway")
        finally:
            if watch is not None:
                watch.close()

    def _say(self, text: str) -> None:
        if self.options.progress_interval_s > 0:
            print(f"[play] {text}", file=self.out, flush=True)

    def _play_once(self, publishers: list[Any], clock_pub: Any, stop: threading.Event, stats: PlayStats) -> None:
        rate = self.options.rate
        t0 = self.messages[0][0]
        t_end = self.messages[-1][0]
        stats.bag_s = (t_end - t0) * 1e-9
        clock_period_ns = int(1e9 / self.options.clock_hz) if self.options.clock_hz > 0 else 0
        last_clock = [-(2**62)]

        def publish_clock(ns: int, force: bool = False) -> None:
            # monotonic within a pass; at most one per clock period of bag time unless forced
            if clock_pub is None or ns < last_clock[0] or (not force and ns - last_clock[0] < clock_period_ns * rate):
                return
            from rosgraph_msgs.msg import Clock

            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
            clock_pub.publish(msg)
            last_clock[0] = ns

        w0 = time.monotonic()
        next_report = w0 + self.options.progress_interval_s
        publish_clock(t0, force=True)
        total = len(self.messages)
        first_wall = None
        wall_step = 1.0 / self.options.clock_hz if self.options.clock_hz > 0 else 0.05
        for i, (ns, idx, data) in enumerate(self.messages):
            target = w0 + (ns - t0) * 1e-9 / rate
            while True:
                now = time.monotonic()
                if now >= target or stop.is_set():
                    break
                stop.wait(min(target - now, wall_step))
                publish_clock(min(ns, t0 + int((time.monotonic() - w0) * rate * 1e9)))  # never past the next message
            if stop.is_set():
                return
            publish_clock(ns)
            publishers[idx].publish(data)
            first_wall = first_wall if first_wall is not None else time.monotonic()
            stats.wall_s = time.monotonic() - first_wall
            stats.messages += 1
            stats.per_topic[self.topics[idx].published] += 1
            if self.options.progress_interval_s > 0 and time.monotonic() >= next_report:
                next_report += self.options.progress_interval_s
                self._say(f"{(ns - t0) * 1e-9:8.2f} / {stats.bag_s:.2f} s bag time, {i + 1}/{total} messages, "
                          f"rate {rate:g}")
        publish_clock(t_end, force=True)
        self._say(f"played {total} messages ({stats.bag_s:.2f} s of bag time) in {stats.wall_s:.2f} s")
