"""Pressure spikes: a barometer sample far from the recent readings is refused (``pressure_spike``).

An ejection charge fired in the logger's bay, or a deployment shock, moves the pressure the
barometer reads by hundreds to thousands of pascals for a fraction of a second (the FIRM
nose-cone boards: 1.4 kPa at main deployment, 2.6-6.9 kPa at apogee). The NIS gate would refuse
those samples as ``gated``, and a burst of them would lock the filter out. Here a sample further
than ``baro.spike_pa`` from the median of the last ``SPIKE_WINDOW_S`` is refused with its own
reason; a deviation lasting longer than ``SPIKE_MAX_S`` is a new level (the history restarts).
The detector reads the raw pressure stream only, so the live node and the offline run
(:meth:`SpikeDetector.scan`) take the same decisions; a sample stamped before the newest one in
the history drops the history stamped after it (a wild stamp cannot make the samples before it
spikes).
"""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

SPIKE_WINDOW_S = 0.5  # the history a sample is compared with, s (a charge's pressure pulse: 10-100 ms)
SPIKE_MAX_S = 1.0  # a deviation lasting longer is a new level (a vent port change), not a spike, s


class SpikeDetector:
    """Sequential spike test of (stamp s, pressure Pa) samples (see the module docstring)."""

    def __init__(self, *, threshold_pa: float, window_s: float = SPIKE_WINDOW_S, max_s: float = SPIKE_MAX_S) -> None:
        """``threshold_pa``: ``baro.spike_pa`` (0: off), Pa; ``window_s``, ``max_s``: s."""
        self.threshold_pa = threshold_pa
        self.window_s = window_s
        self.max_s = max_s
        self._history: deque[tuple[float, float]] = deque()
        self._last_kept = -np.inf  # stamp of the last sample not refused
        self._suspended = False

    @property
    def enabled(self) -> bool:
        return self.threshold_pa > 0.0

    def check(self, t: float, p: float) -> bool:
        """True when the sample at stamp ``t`` (s) with pressure ``p`` (Pa) is a spike."""
        if not self.enabled or self._suspended:
            return False
        h = self._history
        if h and h[-1][0] > t:  # stamps went back: what is stamped after t is not its past
            while h and h[-1][0] > t:
                h.pop()
            self._last_kept = h[-1][0] if h else -np.inf
        while h and t - h[0][0] > self.window_s:
            h.popleft()
        if h:
            ref = float(np.median([v for _, v in h]))
            if abs(p - ref) > self.threshold_pa:
                if t - self._last_kept <= self.max_s:
                    return True
                h.clear()  # the deviation lasted: a new level, not a spike
        h.append((t, p))
        self._last_kept = t
        return False

    def scan(self, t: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.bool_]:
        """:meth:`check` of every sample in order: the spike mask (the state advances)."""
        return np.array([self.check(float(a), float(b)) for a, b in zip(t, p, strict=True)],
                        dtype=bool)

    @contextlib.contextmanager
    def suspended(self) -> Iterator[None]:
        """No test (and no state change) inside: for samples :meth:`scan` has already seen."""
        self._suspended = True
        try:
            yield
        finally:
            self._suspended = False
