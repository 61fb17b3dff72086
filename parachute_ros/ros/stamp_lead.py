"""A lone input stamp far ahead of the filter costs that one sample (``stamp_jump_ahead``).

The filter moves its time to every accepted stamp and refuses samples stamped before it
(``out_of_order``). One message stamped 0.5 s ahead (a driver glitch, a corrupted message) would
therefore cost every sample of the next 0.5 s; the core's own guard (``core/intake/stamps.py``)
only catches jumps beyond ``limits.max_gap_s`` (2 s). :class:`LeadGuard` looks at each input
sample before it is ordered and fused: its *lead* over the filter time (``stamp - filter t``, s).
Ordinarily the lead is at most about one period of the fastest input (2.5 ms at 400 Hz; 20 ms
when only a 50 Hz barometer is left). A sample whose lead exceeds

    limit = max(MIN_LEAD_S, LEAD_FACTOR * typical lead)

(typical lead: a running mean over the admitted samples) is refused, unless the previous refused
sample of the same input lies before it by no more than the limit: the input really continues
from there (a gap: every sensor was silent), and from that second sample on the filter predicts
across the gap as before. A real gap costs one sample of each input; a lone wild stamp costs
itself only. A gap explained by messages of that input lost or shed before the node (the
caller passes their running count, :mod:`.guards`) is not questioned: the sample is taken. No
check before the filter is initialised, nor during the first ``WARM_SAMPLES`` admitted samples
after a (re)start of the bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MIN_LEAD_S = 0.05  # s: never refuse a lead below this (stamp jitter, a few lost messages)
LEAD_FACTOR = 10.0  # times the typical lead
WARM_SAMPLES = 20  # admitted samples before the typical lead is trusted
ALPHA = 0.05  # weight of a new lead in the running mean


@dataclass
class LeadGuard:
    typical_s: float = 0.0  # running mean of the leads of admitted samples, s
    admitted: int = 0
    refused_at: dict[str, float] = field(default_factory=dict)  # input -> stamp of its last refused sample
    dropped: dict[str, int] = field(default_factory=dict)  # input -> its lost/shed count at the last call

    def clear(self) -> None:
        self.typical_s, self.admitted = 0.0, 0
        self.refused_at.clear()  # (dropped: running counts, kept)

    @property
    def limit_s(self) -> float:
        return max(MIN_LEAD_S, LEAD_FACTOR * self.typical_s)

    def admit(self, stream: str, t: float, filter_t: float, initialized: bool, *, dropped: int = 0) -> bool:
        """False: refuse the sample of ``stream`` stamped ``t`` (s) while the filter is at
        ``filter_t`` (s); True: pass it on. ``dropped``: running count of the messages of
        ``stream`` lost or shed before the node."""
        explained = dropped != self.dropped.get(stream, dropped)
        self.dropped[stream] = dropped
        if not initialized:
            self.clear()
            return True
        lead = t - filter_t
        if explained and lead > self.limit_s:  # messages of this input were lost just before: a hole, not a wild stamp
            self.refused_at.pop(stream, None)
            return True
        if self.admitted >= WARM_SAMPLES and lead > self.limit_s:
            previous = self.refused_at.get(stream)
            if previous is None or not 0.0 < t - previous <= self.limit_s:
                self.refused_at[stream] = t
                return False
            self.refused_at.pop(stream)  # confirmed: a gap; not an ordinary lead
            return True
        self.refused_at.pop(stream, None)
        if lead > 0.0:
            self.typical_s = lead if self.typical_s == 0.0 else (1.0 - ALPHA) * self.typical_s + ALPHA * lead
        self.admitted += 1
        return True
