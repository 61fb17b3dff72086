"""A small ``/diagnostics`` publisher (``diagnostic_updater`` is not available as a wheel).

Status names and keys follow ``diagnostic_updater`` as robot_localization uses it:
``"<node>: <task>"`` names (``"descent_estimator: Filter diagnostic updater"``,
``"descent_estimator: imu/data topic status"``), hardware_id ``"none"``, the frequency keys of
``diagnostic_updater.FrequencyStatus`` (``Events in window``, ``Events since startup``,
``Duration of window (s)``, ``Actual frequency (Hz)``, ``Minimum acceptable frequency (Hz)``,
``Maximum acceptable frequency (Hz)``) and ``Latest timestamp delay:`` of ``TimeStampStatus``.

The publisher runs on a steady (wall) clock so that it keeps reporting, at ``period_s``, when a
simulated ``/clock`` stops or runs faster than real time. Task functions never take the node down:
an exception in one becomes an ERROR status naming it.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from parachute_ros.ros.runtime import log, reliable, replace_timer, steady_clock

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
HARDWARE_ID = "none"


def fmt(value: Any) -> str:
    """Diagnostic value text: floats with full precision (repr), everything else str()."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan" if math.isnan(value) else str(value)
    return str(value)


@dataclass
class Status:
    """One DiagnosticStatus under construction; the highest level and its message win."""

    name: str
    level: int = OK
    message: str = "OK"
    values: list[tuple[str, str]] = field(default_factory=list)
    _messages: list[tuple[int, str]] = field(default_factory=list)

    def add(self, key: str, value: Any) -> None:
        self.values.append((key, fmt(value)))

    def add_all(self, items: Mapping[str, Any], prefix: str = "") -> None:
        for k, v in items.items():
            if isinstance(v, Mapping):
                self.add_all(v, f"{prefix}{k}.")
            else:
                self.add(f"{prefix}{k}", v)

    def report(self, level: int, message: str) -> None:
        """Raise the level to ``level`` (never lowers it) and collect ``message``."""
        self._messages.append((level, message))
        self.level = max(self.level, level)
        worst = [m for lv, m in self._messages if lv == self.level]
        self.message = "; ".join(worst) if self.level > OK or worst else self.message

    def to_msg(self) -> DiagnosticStatus:
        return DiagnosticStatus(level=bytes([self.level]), name=self.name, message=self.message,
                                hardware_id=HARDWARE_ID,
                                values=[KeyValue(key=k, value=v) for k, v in self.values])


OUTLIER_SPACINGS = 10.0  # stamp spacings above this multiple of the median are not the rate


class TopicMonitor:
    """Rate (from measurement stamps) and silence (wall clock) of one input topic."""

    def __init__(self, topic: str, *, window_s: float = 5.0) -> None:
        self.topic = topic
        self.window_s = window_s
        self.count = 0
        self._events: deque[tuple[float, float]] = deque()  # (wall s, stamp s)
        self.last_wall: float | None = None
        self.last_stamp: float | None = None
        self.first_stamp: float | None = None

    def tick(self, stamp_s: float, wall_s: float | None = None) -> None:
        wall = time.monotonic() if wall_s is None else wall_s
        self.count += 1
        if self.first_stamp is None:
            self.first_stamp = stamp_s
        self.last_wall, self.last_stamp = wall, stamp_s
        self._events.append((wall, stamp_s))
        self._prune(wall)

    def clear_window(self) -> None:
        """Forget the window (after a time jump the stamps are not comparable)."""
        self._events.clear()

    def _prune(self, wall: float) -> None:
        while self._events and wall - self._events[0][0] > self.window_s:
            self._events.popleft()

    def frequency_hz(self, wall: float) -> float:
        """Messages per second of stamp time over the window: the number of spacings between the
        sorted stamps divided by their sum, leaving out spacings above OUTLIER_SPACINGS times the
        median one. A lone wild stamp (an hour off) makes two such spacings (or one, at an end)
        and does not change the figure; a real silence is reported by its timeout."""
        self._prune(wall)
        if len(self._events) < 2:
            return 0.0
        gaps = np.diff(np.sort(np.fromiter((s for _, s in self._events), dtype=np.float64)))
        positive = gaps[gaps > 0]
        if not positive.size:
            return 0.0
        gaps = gaps[gaps <= OUTLIER_SPACINGS * float(np.median(positive))]
        span = float(gaps.sum())
        return gaps.size / span if span > 0 else 0.0

    def silence_s(self, wall: float) -> float | None:
        return None if self.last_wall is None else wall - self.last_wall

    def status(self, name: str, *, min_hz: float, max_hz: float, timeout_s: float,
               expected: bool, ros_now_s: float | None = None,
               wall_s: float | None = None) -> Status:
        wall = time.monotonic() if wall_s is None else wall_s
        st = Status(name, message="Desired frequency met")
        freq = self.frequency_hz(wall)
        silence = self.silence_s(wall)
        st.add("Events in window", len(self._events))
        st.add("Events since startup", self.count)
        st.add("Duration of window (s)", self.window_s)
        st.add("Actual frequency (Hz)", freq)
        if min_hz > 0:
            st.add("Minimum acceptable frequency (Hz)", min_hz)
        if math.isfinite(max_hz):
            st.add("Maximum acceptable frequency (Hz)", max_hz)
        st.add("Seconds since last message (wall)", -1.0 if silence is None else silence)
        if ros_now_s is not None and self.last_stamp is not None:
            st.add("Latest timestamp delay:", ros_now_s - self.last_stamp)
        st.add("Timeout (s)", timeout_s)
        if self.first_stamp is not None:
            st.add("First message stamp (s)", self.first_stamp)
            st.add("Last message stamp (s)", self.last_stamp)
        if not expected:
            st.message = f"{self.topic} not used in this mode"
            return st
        if silence is None:
            st.report(ERROR, f"no message on {self.topic} yet")
        elif silence > timeout_s:
            st.report(ERROR, f"no message on {self.topic} for {silence:.1f} s (timeout "
                             f"{timeout_s:g} s)")
        elif len(self._events) >= 2 and freq < min_hz:
            st.report(WARN, f"Frequency too low: {freq:.3g} Hz < {min_hz:g} Hz")
        elif len(self._events) >= 2 and freq > max_hz:
            st.report(WARN, f"Frequency too high: {freq:.3g} Hz > {max_hz:g} Hz")
        return st


class DiagnosticsPublisher:
    """Publishes the statuses of ``tasks`` on ``/diagnostics`` every ``period_s`` (wall clock)."""

    def __init__(self, node: Node, tasks: Sequence[tuple[str, Callable[[], Status]]], *,
                 period_s: float = 1.0, on_publish: Callable[[Iterable[Status]], None] | None = None
                 ) -> None:
        self._node = node
        self._tasks = list(tasks)
        self._on_publish = on_publish
        self.published = 0
        self.task_failures = 0
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", reliable(10))
        self.timer = node.create_timer(period_s, self.publish_now, clock=steady_clock())

    def set_period(self, period_s: float) -> None:
        self.timer = replace_timer(self._node, self.timer, period_s, self.publish_now)

    def collect(self) -> list[Status]:
        out = []
        for name, task in self._tasks:
            try:
                out.append(task())
            except Exception as err:  # a reporting bug must not take the node down
                self.task_failures += 1
                st = Status(name)
                st.report(ERROR, f"diagnostic task failed: {type(err).__name__}: {err}")
                out.append(st)
        return out

    def publish_now(self) -> None:
        try:
            statuses = self.collect()
            msg = DiagnosticArray(status=[s.to_msg() for s in statuses])
            msg.header.stamp = self._node.get_clock().now().to_msg()
            self.pub.publish(msg)
            self.published += 1
            if self._on_publish is not None:
                self._on_publish(statuses)
        except Exception as err:
            self.task_failures += 1
            log(self._node).error(f"publishing diagnostics failed: {type(err).__name__}: "
                                          f"{err}")
