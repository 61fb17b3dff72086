"""Record live ROS 2 topics into a bag (raw subscriptions, no deserialization).

:class:`BagRecorder` subscribes with ``raw=True`` and writes the serialized bytes as received.
Message types come from the ROS graph (discovered publishers) or from ``types``; topics that
appear later are picked up while recording (the graph is polled every 0.5 s). The subscription
QoS is reliable only if every discovered publisher is (best effort otherwise), and the
publishers' offered QoS is stored in the bag metadata. The receive time written to the bag is
the node clock at reception (system time, or ``/clock`` with ``use_sim_time``). Recording stops
on ``stop``, after ``duration_s`` or on KeyboardInterrupt, and always closes the bag properly.
Types must be known to the ROS 2 Jazzy typestore of ``rosbags`` (their schemas are embedded).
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
from parachute_ros.bag.messages import typestore
from parachute_ros.bag.writer import BagWriter


@dataclass(frozen=True, kw_only=True)
class RecordOptions:
    topics: Sequence[str]
    types: dict[str, str] = field(default_factory=dict)  # topic -> pkg/msg/Type (skip discovery)
    storage: str = "mcap"
    duration_s: float | None = None  # s of wall time; None: until stopped
    force: bool = False
    use_sim_time: bool = False
    queue_depth: int = 1000
    progress_interval_s: float = 5.0  # 0: silent


@dataclass
class RecordStats:
    counts: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    missing: list[str] = field(default_factory=list)  # topics never seen


class BagRecorder:
    def __init__(self, out: str | Path, options: RecordOptions, *, node: Any = None, out_stream: TextIO | None = None):
        if not options.topics:
            raise BagError("record: give at least one topic")
        for topic in options.topics:
            if not topic.startswith("/"):
                raise BagError(f"record: topic {topic!r} must be an absolute name (start with /)")
        for topic, msgtype in options.types.items():
            if msgtype not in typestore().types:
                raise BagError(f"record: type {msgtype!r} of {topic!r} is not a ROS 2 Jazzy message type known to "
                               "the typestore")
        self.out = Path(out)
        self.options = options
        self._node = node
        self._stream = out_stream if out_stream is not None else sys.stderr
        self._writer = BagWriter(self.out, storage=options.storage, force=options.force, buffered=False)
        self._subs: dict[str, Any] = {}
        self._lock = threading.Lock()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return dict(self._writer.counts)

    def _say(self, text: str) -> None:
        if self.options.progress_interval_s > 0:
            print(f"[record] {text}", file=self._stream, flush=True)

    def _try_subscribe(self, node: Any) -> None:
        from parachute_ros.bag.qos import message_class, subscription_profile, to_bag_qos

        graph = dict(node.get_topic_names_and_types())
        for topic in self.options.topics:
            if topic in self._subs:
                continue
            msgtype = self.options.types.get(topic) or next(iter(graph.get(topic, [])), None)
            if msgtype is None:
                continue
            if msgtype not in typestore().types:
                self._say(f"skipping {topic}: type {msgtype} is not in the ROS 2 Jazzy typestore")
                self._subs[topic] = None
                continue
            offered = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
            self._writer.add_topic(topic, msgtype, qos=[to_bag_qos(p) for p in offered[:1]] or None)
            qos = subscription_profile(offered, depth=self.options.queue_depth)

            def callback(data: bytes, topic: str = topic) -> None:
                ns = node.get_clock().now().nanoseconds
                with self._lock:
                    self._writer.write(topic, max(int(ns), 0), data)

            self._subs[topic] = node.create_subscription(message_class(msgtype), topic, callback, qos, raw=True)
            self._say(f"recording {topic} ({msgtype}, {qos.reliability.name.lower()})")

    def run(self, stop: threading.Event | None = None) -> RecordStats:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions
        from rclpy.utilities import ok as rclpy_ok

        stop = stop or threading.Event()
        inited = False
        if self._node is None and not rclpy_ok():
            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # never parse sys.argv
            inited = True
        sim_time = Parameter("use_sim_time", value=self.options.use_sim_time)  # type: ignore[no-untyped-call]
        node = self._node or rclpy.create_node("parachute_bag_recorder", parameter_overrides=[sim_time])
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        stats = RecordStats()
        self._writer.open()
        w0 = time.monotonic()
        next_poll, next_report = w0, w0 + self.options.progress_interval_s
        try:
            while not stop.is_set():
                now = time.monotonic()
                if self.options.duration_s is not None and now - w0 >= self.options.duration_s:
                    break
                if now >= next_poll:
                    self._try_subscribe(node)
                    next_poll = now + 0.5
                if self.options.progress_interval_s > 0 and now >= next_report:
                    next_report += self.options.progress_interval_s
                    self._say(", ".join(f"{t}: {n}" for t, n in self._writer.counts.items()) or "no topic yet")
                executor.spin_once(timeout_sec=0.05)
        finally:
            stats.wall_s = time.monotonic() - w0
            for sub in self._subs.values():
                if sub is not None:
                    node.destroy_subscription(sub)
            executor.remove_node(node)
            with self._lock:
                self._writer.close()
            stats.counts = dict(self._writer.counts)
            stats.missing = [t for t in self.options.topics if t not in self._subs]
            if self._node is None:
                node.destroy_node()
            if inited and rclpy_ok():
                rclpy.shutdown()
        return stats
