"""Waiting for consumers to be *ready*, not merely discovered: latched ``<node>/ready`` topics.

A node that needs time before it can take data (``descent_estimator`` loads, or with a cold
numba cache compiles, its filter step) publishes ``std_msgs/msg/Bool`` on ``~/ready`` with
RELIABLE, KEEP_LAST(1), TRANSIENT_LOCAL QoS: false while it gets ready, true once it is
(msg_docs/topics.md). :class:`ReadyWatch` subscribes to given ready topics, or to every
``.../ready`` Bool topic that appears in the graph, and reads them without an executor (the
player publishes from a thread that does not spin).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

READY_TYPE = "std_msgs/msg/Bool"


class ReadyWatch:
    """Last value of each watched ready topic (None: subscribed, nothing received yet)."""

    def __init__(self, node: Any, topics: Sequence[str] | None = None) -> None:
        """``topics``: the ready topics to watch; None: every ``*/ready`` Bool topic in the graph."""
        self.node = node
        self.auto = topics is None
        self._subs: dict[str, Any] = {}
        self.values: dict[str, bool | None] = {}
        for topic in topics or ():
            self._subscribe(topic)

    def _subscribe(self, topic: str) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool

        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,  # type: ignore[no-untyped-call]
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._subs[topic] = self.node.create_subscription(Bool, topic, lambda msg: self._set(topic, msg), qos)
        self.values[topic] = None

    def _set(self, topic: str, msg: Any) -> None:
        self.values[topic] = bool(msg.data)

    def poll(self) -> dict[str, bool | None]:
        """Discover new ready topics (auto mode), take what arrived; returns :attr:`values`."""
        if self.auto:
            for name, types in self.node.get_topic_names_and_types():
                if name.endswith("/ready") and READY_TYPE in types and name not in self._subs:
                    self._subscribe(name)
        for topic, sub in self._subs.items():
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    self._set(topic, got[0])
        return self.values

    def waiting_for(self) -> list[str]:
        """Watched topics that are not (yet) true."""
        return [t for t, v in self.values.items() if v is not True]

    def close(self) -> None:
        for sub in self._subs.values():
            self.node.destroy_subscription(sub)
        self._subs.clear()
