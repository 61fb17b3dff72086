"""An in-process observer of the pipeline: ROS graph queries and a count of published estimates.

Used by the launcher to know when the nodes are up (their subscriptions and publishers are in
the graph, and their latched ``~/ready`` topics say true) and when the estimator has worked
through its input queue after the bag ended (no new ``estimate/odometry`` message for a while);
it keeps the header stamps of the estimates it counted (coverage, :mod:`.coverage`). Own rclpy
context, spun in a daemon thread.
"""

from __future__ import annotations

import contextlib
import functools
import json
import threading
import time
from typing import Any

from parachute_ros.ros.coverage import FILTER_STATUS
from parachute_ros.ros.live_status import Figures
from parachute_ros.ros.runtime import destroy, latched, reliable


class Probe:
    def __init__(self, *, count_topic: str = "/estimate/odometry", ready_topics: tuple[str, ...] = (),
                 status: bool = False) -> None:
        """``status``: also keep the figures of the live status line (:mod:`.live_status`)."""
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import Bool

        self._rclpy = rclpy
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("parachute_up_probe", context=self.ctx)
        self.count = 0
        self.last_wall: float | None = None
        self.stamps: list[int] = []  # header stamps (ns) of the counted messages, in arrival order
        self.node.create_subscription(Odometry, count_topic, self._on_msg, reliable(1000))
        self.ready: dict[str, bool] = {}  # ready topic -> last value (absent: nothing received yet)
        for topic in ready_topics:
            self.node.create_subscription(Bool, topic, functools.partial(self._on_ready, topic), latched())
        self.figures = Figures()
        if status:
            self._status_subscriptions()
        self._executor = SingleThreadedExecutor(context=self.ctx)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_msg(self, msg: Any) -> None:
        self.count += 1
        st = msg.header.stamp
        self.stamps.append(int(st.sec) * 1_000_000_000 + int(st.nanosec))
        self.last_wall = time.monotonic()

    def _status_subscriptions(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from parachute_ros_interfaces.msg import DescentEstimate
        from std_msgs.msg import String

        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, reliable(50))
        self.node.create_subscription(String, "/stability/report", self._on_report, reliable(10))
        self.node.create_subscription(DescentEstimate, "/estimate", self._on_estimate, reliable(10))

    def _on_estimate(self, msg: Any) -> None:
        f = self.figures
        f.altitude_m, f.descent_rate_m_s, f.pitch_rad = msg.altitude, msg.descent_rate, msg.pitch

    def _on_diagnostics(self, msg: Any) -> None:
        for st in msg.status:
            if st.name == FILTER_STATUS:
                self.figures.on_filter_status(time.monotonic(), {kv.key: kv.value for kv in st.values})

    def _on_report(self, msg: Any) -> None:
        with contextlib.suppress(ValueError, TypeError, AttributeError):
            self.figures.on_report(json.loads(msg.data))

    def _on_ready(self, topic: str, msg: Any) -> None:
        self.ready[topic] = bool(msg.data)

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self._stop.is_set():
                    return
                raise

    def subscribers(self, topic: str) -> int:
        return int(self.node.count_subscribers(topic))

    def publishers(self, topic: str) -> int:
        return int(self.node.count_publishers(topic))

    def idle_for(self) -> float:
        """Seconds since the last counted message (since now if none yet)."""
        return 0.0 if self.last_wall is None else time.monotonic() - self.last_wall

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        destroy(self.node)
        self._rclpy.shutdown(context=self.ctx)
