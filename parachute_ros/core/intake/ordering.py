"""Release samples of several input topics in header-stamp order (ties: stream order).

The offline ``estimate`` feeds the filter the bag's samples sorted by stamp (IMU first on equal
stamps). Over DDS two topics interleave by arrival, and an executor that falls behind may take an
IMU message before an earlier barometer message; the filter would then refuse the late one as
``out_of_order``. :class:`StampMerger` holds a sample until no earlier sample can still come:

a sample at stamp t is released when, for every other *live* stream s, either s has already
delivered a stamp >= t, or s's next stamp cannot be earlier than t (its last stamp plus half its
smallest recent interval is beyond t; this holds for regular streams whose stamp jitter stays below
a sixth of their period). A stream is live once it has delivered a sample, until it
has been silent for ``silent_s`` (wall clock): a stream that lags behind (the executor is working
through its backlog) keeps holding the others, a stream that stopped does not. When data starts
(first sample after construction or :meth:`clear`) a stream not yet seen holds the others for
``startup_wait_s``. More than ``max_held`` held samples force the oldest out. A sample older than
the last released stamp is passed on at once (the filter counts it as out of order, or a time
jump has happened); one more than ``jump_s`` older means the stamps jumped back: what is held is
released, the history forgotten, and the new time base ordered from there (``restarts``).
:meth:`flush` (from a timer) releases what a silent stream was holding.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass
class _Stream:
    priority: int
    last_t: float | None = None
    last_wall: float | None = None
    intervals: deque[float] = field(default_factory=lambda: deque(maxlen=20))

    def min_gap(self) -> float:
        return 0.5 * min(self.intervals) if self.intervals else 0.0


class StampMerger:
    def __init__(self, streams: Sequence[str], *, silent_s: float = 0.25, startup_wait_s: float = 0.5,
                 max_held: int = 20000, jump_s: float = 2.0) -> None:
        self.silent_s = silent_s
        self.jump_s = jump_s  # a sample this much older than the last released one starts a new time base
        self.startup_wait_s = startup_wait_s
        self.max_held = max_held
        self._streams = {name: _Stream(i) for i, name in enumerate(streams)}
        self._heap: list[tuple[float, int, int, float, str, Any]] = []
        self._seq = itertools.count()
        self._start: float | None = None  # wall time of the first sample
        self.last_released: float | None = None
        self.held_max = 0  # largest number of samples held at once
        self.forced = 0  # samples released by the max_held rule
        self.passed_late = 0  # samples older than the last released one, passed on at once
        self.restarts = 0  # stamps jumped back by more than jump_s: held samples released, history forgotten

    def __len__(self) -> int:
        return len(self._heap)

    def clear(self) -> list[Any]:
        """Drop the held samples and the stream history (after a time jump); returns them."""
        dropped = [item for *_, item in sorted(self._heap)]
        self._heap.clear()
        for s in self._streams.values():
            s.last_t, s.last_wall = None, None
            s.intervals.clear()
        self.last_released = None
        self._start = None
        return dropped

    def push(self, stream: str, t: float, item: Any, now: float | None = None) -> list[Any]:
        """Add a sample; returns the samples now releasable, in order."""
        wall = time.monotonic() if now is None else now
        s = self._streams[stream]
        if self._start is None:
            self._start = wall
        if self.last_released is not None and t < self.last_released - self.jump_s:
            self.restarts += 1  # stamps jumped back (no clock jump told us): order the new time base again
            out = self.drain()
            self.clear()
            return out + self.push(stream, t, item, wall)
        if self.last_released is not None and t < self.last_released:
            self.passed_late += 1
            return [item]  # late or after a time jump: no point in holding it
        if s.last_t is not None and t > s.last_t:
            s.intervals.append(t - s.last_t)
        s.last_t = t if s.last_t is None else max(s.last_t, t)
        s.last_wall = wall
        heapq.heappush(self._heap, (t, s.priority, next(self._seq), wall, stream, item))
        self.held_max = max(self.held_max, len(self._heap))
        return self._release(wall)

    def flush(self, now: float | None = None) -> list[Any]:
        """Samples releasable now (call periodically so a silent stream cannot stall output)."""
        return self._release(time.monotonic() if now is None else now)

    def drain(self) -> list[Any]:
        """Everything held, in order (shutdown)."""
        out = [item for *_, item in sorted(self._heap)]
        self._heap.clear()
        return out

    def _blocked_by(self, name: str, s: _Stream, t: float, wall: float) -> bool:
        if s.last_t is None:
            return self._start is not None and wall - self._start < self.startup_wait_s
        if s.last_wall is not None and wall - s.last_wall > self.silent_s:
            return False
        return s.last_t < t and s.last_t + s.min_gap() <= t

    def _release(self, wall: float) -> list[Any]:
        out = []
        while self._heap:
            t, _, _, _, stream, item = self._heap[0]
            overfull = len(self._heap) > self.max_held
            if not overfull and any(self._blocked_by(n, s, t, wall)
                                    for n, s in self._streams.items() if n != stream):
                break
            if overfull:
                self.forced += 1
            heapq.heappop(self._heap)
            self.last_released = t
            out.append(item)
        return out
