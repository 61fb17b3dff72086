"""Take the queued messages of both inputs in one callback and merge them by header stamp.

The executor serves the node's input queues in turns, one message of each per turn. When the
node has fallen behind (a stall, a loaded machine) that is not the arrival order: the queue of
the faster stream drains last, and the other stream's samples reach the filter after later
samples of the faster one (a barometer sample behind IMU samples stamped after it is late, see
:mod:`.arrival`). :class:`InputBatcher` therefore takes, in each input callback, up to
``max_take`` more messages from each queue and merges them by header stamp (IMU first on equal
stamps), each input kept in its own arrival order. A queue that still holds messages after
``max_take`` (it was not emptied) bounds what can be merged: messages of the other input stamped
after its last taken stamp stay pending for the next callback (``pending``; the node's 20 ms
flush timer calls :meth:`InputBatcher.poll` while any are pending). ``max_take`` bounds
the time one callback takes, so that the node's clock (``/clock``, served between callbacks) and
its timers keep up. It also saves the executor's per-message overhead (wait set, task) while the
node catches up; when the node keeps up the queues are empty and a callback costs two takes that
return nothing.
"""

from __future__ import annotations

from collections import deque
from typing import Any

MAX_TAKE = 40  # messages taken from one input queue per callback at most


def stamp_ns(msg: Any) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


class InputBatcher:
    def __init__(self, subscriptions: dict[str, Any], *, max_take: int = MAX_TAKE) -> None:
        self.subscriptions = subscriptions  # stream name ("imu", "baro") -> rclpy Subscription
        self.max_take = max_take
        self.pending: dict[str, deque[tuple[Any, Any]]] = {name: deque() for name in subscriptions}
        self.batch_max = 0  # most messages handed on by one callback

    def __len__(self) -> int:
        return sum(len(q) for q in self.pending.values())

    def take(self, stream: str, msg: Any, info: Any) -> list[tuple[str, Any, Any]]:
        """(stream, message, message info) to handle now, in order: the pending ones, the
        callback's message and what the queues held, merged by stamp up to the horizon."""
        self.pending[stream].append((msg, info))
        return self.poll()

    def poll(self) -> list[tuple[str, Any, Any]]:
        """As :meth:`take` without a new message (from a timer: a queue emptied by exactly
        ``max_take`` messages leaves pending messages no callback would release)."""
        queues = self.pending
        horizon: int | None = None
        for name, sub in self.subscriptions.items():
            q = queues[name]
            with sub.handle:
                for _ in range(self.max_take):
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    q.append(got)
                else:  # not emptied: a later message of this input may be stamped before the others
                    last = stamp_ns(q[-1][0])
                    horizon = last if horizon is None else min(horizon, last)
        out: list[tuple[str, Any, Any]] = []
        names = list(queues)
        while True:
            best, best_t = None, None
            for name in names:  # IMU first on equal stamps (the order of ``subscriptions``)
                q = queues[name]
                if q:
                    t = stamp_ns(q[0][0])
                    if (horizon is None or t <= horizon) and (best_t is None or t < best_t):
                        best, best_t = name, t
            if best is None:
                break
            out.append((best, *queues[best].popleft()))
        self.batch_max = max(self.batch_max, len(out))
        return out
