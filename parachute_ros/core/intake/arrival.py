"""Arrival ordering (``node.ordering: arrival``, the default): IMU samples are not held.

The stamp-order merger (:mod:`.ordering`, ``node.ordering: stamp``) holds an IMU sample until the
barometer cannot deliver an earlier stamp any more: up to half a barometer period (10 ms at
50 Hz) of latency whatever the compute cost. Here instead:

* an **IMU** sample that arrives fresh is released at once (after the held barometer samples
  stamped before it: stamp order, IMU first on equal stamps, as the offline ``estimate``);
* a **barometer** sample is held until the IMU stream has delivered a stamp at or after its own,
  or cannot deliver an earlier one any more (its last stamp plus half its smallest recent
  interval is beyond it): at most about one IMU period, so it never moves the filter past IMU
  samples still to come;
* a barometer sample that still arrives after a later IMU sample was released is passed on at
  once (``passed_late``); the node fuses it at the filter time if it is late by at most
  ``node.late_baro_tolerance_s`` (:class:`LateBaro`), else the filter refuses it (``out_of_order``).

A stream stops holding the other when it is silent: ``silent_s`` (wall clock) since its last
sample and at least two samples of the other received since then, or nothing received at all for
``silent_s``. A flush (:meth:`ArrivalOrder.flush`, from a timer) that runs late (the executor was
busy for more than ``3 * flush_period_s``) releases nothing: messages queued meanwhile are not
silence. Before the first sample of the other stream (start-up, after :meth:`clear`) a held
sample waits up to ``startup_wait_s``. A stamp more than ``jump_s`` before the last released one
means the stamps jumped back: the held samples are released (old time base first) and the
history forgotten (``restarts``). More than ``max_held`` held samples force the oldest out.
Same interface as :class:`.ordering.StampMerger`.

The executor serves the two input queues in turns (one message of each per turn): after a stall
the queue of the faster stream would drain last and the other's samples arrive late. The node
therefore takes the queued messages of both inputs in one callback and merges them by stamp
before they come here (:mod:`.batching`).
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any


@dataclass
class _Stream:
    priority: int
    last_t: float | None = None
    last_wall: float | None = None
    others_since: int = 0  # samples of the other stream received since this one's last
    intervals: deque[float] = field(default_factory=lambda: deque(maxlen=20))

    def min_gap(self) -> float:
        return 0.5 * min(self.intervals) if self.intervals else 0.0


class ArrivalOrder:
    def __init__(self, *, use_imu: bool, silent_s: float = 0.25, startup_wait_s: float = 0.5,
                 max_held: int = 20000, jump_s: float = 2.0, flush_period_s: float = 0.02) -> None:
        self.use_imu = use_imu  # False (baro_only): nothing is ever held
        self.silent_s = silent_s
        self.startup_wait_s = startup_wait_s
        self.max_held = max_held
        self.jump_s = jump_s
        self.flush_period_s = flush_period_s
        self._streams = {"imu": _Stream(0), "baro": _Stream(1)}
        self._heap: list[tuple[float, int, int, str, Any, bool]] = []
        self._seq = itertools.count()
        self._start: float | None = None
        self._last_any: float | None = None  # wall s of the last sample of any stream
        self._last_flush: float | None = None
        self.last_released: float | None = None
        self.held_max = 0
        self.forced = 0  # released by the max_held rule
        self.passed_late = 0  # samples stamped before one already released
        self.restarts = 0  # stamps jumped back by more than jump_s

    def __len__(self) -> int:
        return len(self._heap)

    def clear(self) -> list[Any]:
        """Drop the held samples and the history (reset, time jump); returns them."""
        dropped = self.drain()
        for s in self._streams.values():
            s.last_t = s.last_wall = None
            s.others_since = 0
            s.intervals.clear()
        self.last_released = self._start = self._last_any = None
        return dropped

    def drain(self) -> list[Any]:
        """Everything held, in order (shutdown)."""
        out = [entry[4] for entry in sorted(self._heap)]
        self._heap.clear()
        return out

    def push(self, stream: str, t: float, item: Any, now: float | None = None) -> list[Any]:
        """Add a sample (``t`` its header stamp, s); returns the samples to process now, in order."""
        wall = time.monotonic() if now is None else now
        if not self.use_imu:
            return [item]
        if self.last_released is not None and t < self.last_released - self.jump_s:
            self.restarts += 1
            out = self.drain()
            self.clear()
            return out + self.push(stream, t, item, wall)
        if self._start is None:
            self._start = wall
        self._last_any = wall
        s = self._streams[stream]
        other = self._streams["baro" if stream == "imu" else "imu"]
        other.others_since += 1
        s.others_since = 0
        if self.last_released is not None and t < self.last_released:
            self.passed_late += stream == "baro"
            return [item]
        if s.last_t is not None and t > s.last_t:
            s.intervals.append(t - s.last_t)
        s.last_t = t if s.last_t is None else max(s.last_t, t)
        s.last_wall = wall
        heapq.heappush(self._heap, (t, s.priority, next(self._seq), stream, item, stream == "baro"))
        self.held_max = max(self.held_max, len(self._heap))
        return self._release(wall)

    def flush(self, now: float | None = None) -> list[Any]:
        """Held samples a silent stream no longer holds (call from a periodic timer)."""
        wall = time.monotonic() if now is None else now
        late = self._last_flush is not None and wall - self._last_flush > 3.0 * self.flush_period_s
        self._last_flush = wall
        return [] if late or not self._heap else self._release(wall)

    # ---- internals -------------------------------------------------------------------------
    def _blocked(self, stream: str, t: float, wall: float) -> bool:
        other = self._streams["baro" if stream == "imu" else "imu"]
        if self._last_any is not None and wall - self._last_any > self.silent_s:
            return False  # nothing arrives at all
        if other.last_t is None:
            return self._start is not None and wall - self._start < self.startup_wait_s
        if other.last_wall is not None and wall - other.last_wall > self.silent_s and other.others_since >= 2:
            return False  # the other stream is silent while this one goes on
        return other.last_t < t and other.last_t + other.min_gap() <= t

    def _release(self, wall: float) -> list[Any]:
        out = []
        while self._heap:
            t, _, _, stream, item, may_wait = self._heap[0]
            overfull = len(self._heap) > self.max_held
            if not overfull and may_wait and self._blocked(stream, t, wall):
                break
            self.forced += overfull
            heapq.heappop(self._heap)
            self.last_released = t if self.last_released is None else max(self.last_released, t)
            out.append(item)
        return out


@dataclass
class LateBaro:
    """Fuse a barometer sample late by at most ``tolerance_s`` at the filter time (counted).

    ``fused``: late samples fused at the filter time; ``worst_s``: the largest lateness fused
    (filter time minus the sample's stamp, s). A sample stamped at or before the previous
    barometer sample is left alone (the filter counts ``duplicate_stamp`` / ``out_of_order``):
    a duplicate is given the previous sample's filter time, so that it stays a duplicate.
    """

    tolerance_s: float = 0.05
    fused: int = 0
    worst_s: float = 0.0
    _prev: tuple[float, float] | None = None  # (stamp, time it was fused at) of the last baro

    def clear(self) -> None:
        self._prev = None

    def stamp_for(self, t: float, filter_t: float, initialized: bool) -> float:
        """The stamp to give the filter for a barometer sample stamped ``t`` (s)."""
        prev = self._prev
        if prev is not None and t <= prev[0]:
            return prev[1] if t == prev[0] else t
        use = t
        lateness = filter_t - t
        fresh = prev is None or filter_t > prev[1]  # two late samples at one filter time: the second is not
        if initialized and fresh and 0.0 < lateness <= self.tolerance_s:
            use = filter_t
            self.fused += 1
            self.worst_s = max(self.worst_s, lateness)
        self._prev = (t, use)
        return use
