"""Stamp-jump guard of the running filter: a lone wild stamp is refused, a real jump resets
(the cases and their tests: the stamp rows of docs/reliability.md).

* **backwards jump** (driver restarted, recordings concatenated, a bag looped without a
  ``/clock``): every later sample would be older than the filter time and refused for ever.
  Once ``confirmations`` consecutive samples of one stream are more than ``limits.max_gap_s``
  behind the filter time *and form a run of the new time base* (strictly increasing, each at most
  ``limits.max_gap_s`` after the previous one, spanning at least ``confirm_span_s``), the filter
  resets (``stamps_jumped_back``); the earlier ones of the run count as ``out_of_order``, and a
  few wild stamps alone are only refused.
* **forward outlier** (one message stamped far ahead): it would look like a gap and reset the
  filter, after which every good sample is late. A sample more than ``limits.max_gap_s`` ahead is
  refused (``stamp_jump_unconfirmed``) unless the previous sample of its stream was also that far
  ahead and at most ``limits.max_gap_s`` before it: a real gap is confirmed by the second sample
  after it (reset ``time_gap``).

The guard only applies while the filter is initialised; before, any stamp may start it.
"""

from __future__ import annotations

from typing import Protocol


class _Filter(Protocol):
    """What the guard needs of a filter (the planar ``DescentEstimator``, the 3-D live one)."""

    @property
    def initialized(self) -> bool: ...

    @property
    def t(self) -> float: ...

    def reset(self, reason: str) -> None: ...


class StampGuard:
    """Per-stream bookkeeping of stamps far from the filter time."""

    def __init__(self, *, confirmations: int = 3, confirm_span_s: float = 0.05) -> None:
        self.confirmations = confirmations
        self.confirm_span_s = confirm_span_s  # s of stamp time the run behind must span
        self._behind: dict[str, tuple[int, float, float]] = {}  # stream -> (samples, first, last stamp s)
        self._ahead: dict[str, float] = {}  # stream -> stamp (s) of the last refused far-ahead sample

    def clear(self) -> None:
        self._behind.clear()
        self._ahead.clear()

    def verdict(self, kind: str, t: float, filter_t: float, max_gap_s: float) -> str | None:
        """``"stamps_jumped_back"`` (reset now), ``"stamp_jump_unconfirmed"`` (refuse) or None.

        ``t`` and ``filter_t`` in s on the measurement clock; ``max_gap_s`` in s.
        """
        if filter_t - t > max_gap_s:
            self._ahead.pop(kind, None)
            n, first, last = self._behind.get(kind, (0, t, t))
            n, first = (n + 1, first) if n and 0.0 < t - last <= max_gap_s else (1, t)  # else a new run
            if n >= self.confirmations and t - first >= self.confirm_span_s:
                self.clear()
                return "stamps_jumped_back"
            self._behind[kind] = (n, first, t)
            return None  # the filter counts it as out_of_order
        self._behind.pop(kind, None)
        if t - filter_t > max_gap_s:
            previous = self._ahead.get(kind)
            if previous is not None and 0.0 < t - previous <= max_gap_s:
                self._ahead.pop(kind)
                return None  # confirmed: the filter handles the gap (reset "time_gap")
            self._ahead[kind] = t
            return "stamp_jump_unconfirmed"
        self._ahead.pop(kind, None)
        return None

    def saw_ordinary(self, kind: str) -> None:
        """A run of samples of ``kind`` within ``limits.max_gap_s`` of the filter time was taken
        (the offline loop): what :meth:`verdict` does for each of them."""
        self._behind.pop(kind, None)
        self._ahead.pop(kind, None)

    def intercept(self, est: _Filter, kind: str, t: float, max_gap_s: float) -> str | None:
        """Apply the verdict to an initialised filter: resets it on a confirmed backwards jump;
        returns the refusal reason for a sample that must not be used, else None."""
        if not est.initialized:
            self.clear()
            return None
        verdict = self.verdict(kind, t, est.t, max_gap_s)
        if verdict == "stamps_jumped_back":
            est.reset(verdict)
            return None
        return verdict
