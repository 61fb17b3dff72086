"""Flight phases of a log from its barometer (and IMU, and the logger's own state column).

:func:`detect_phases` finds, on the barometric altitude (ISA, spikes removed by a 0.5 s running
median):

* the **flight segment**: logs hold chunks long before the flight (a pad segment, then a time
  gap of minutes); the segment between gaps above ``max_gap_s`` with the largest altitude
  range is the flight, the others are reported as ``far_segment`` phases and not estimated;
* **apogee**: the highest point, when the log climbs there by more than ``min_climb_m`` (else
  the log is a drop: the descent starts at its first sample, or after a still stretch: the
  release); the logger's state (AltOS ``drogue``, FIRM ``F``) gives it when present;
* **main deployment**: the best two-level fit of the descent rate between apogee and landing,
  when the levels differ by more than ``min_rate_ratio``; the logger's ``main`` state, or the
  IMU's largest shock near the change, sets the instant;
* **landing**: the first time the altitude comes within a few metres of where the log ends,
  when it ends at rest.

Each canopy's *steady* window starts once the equivalent descent rate (v sqrt(rho / rho_ref),
constant in a steady descent) is within ``steady_tolerance`` of its level and
``settle_s`` after the deployment, and ends ``settle_s`` before the next event: inflation
transients and deployment shocks are left out. :func:`reference_descent_rate` is the
barometric-derivative reference (a linear fit over a centred ``window_s``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.model import atmosphere

Array = NDArray[np.float64]
APOGEE_STATES = ("drogue", "F")  # AltOS state_name, FIRM state_letter (free fall from apogee)
MAIN_STATES = ("main",)


@dataclass(frozen=True)
class Phase:
    name: str  # far_segment, still, ascent, drogue, main, descent (one canopy), landed
    t0: float  # s, stamps
    t1: float
    steady: tuple[float, float] | None = None  # the window a fully deployed model holds


@dataclass
class Flight:
    phases: list[Phase]
    events: dict[str, float] = field(default_factory=dict)  # apogee, main_deployment, landing, ...
    how: dict[str, str] = field(default_factory=dict)

    def steady(self) -> list[Phase]:
        return [p for p in self.phases if p.steady is not None]


def running_median(t: Array, x: Array, window_s: float) -> Array:
    """Median over a centred window of about ``window_s`` (in samples of the median spacing)."""
    if x.size < 3:
        return x.copy()
    k = max(1, round(0.5 * window_s / float(np.median(np.diff(t)))))
    pad = np.pad(x, k, mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * k + 1)
    return np.asarray(np.median(win, axis=1), dtype=float)


def reference_descent_rate(t: Array, altitude: Array, window_s: float = 3.0) -> Array:
    """Descent rate (m/s, down +) at each sample: minus the slope of a least-squares line through
    the altitudes within ``window_s`` centred on it (NaN where fewer than 5 samples)."""
    t = t - t[0] if t.size else t  # sums of t^2 at epoch scale would cancel
    lo = np.searchsorted(t, t - 0.5 * window_s, side="left")
    hi = np.searchsorted(t, t + 0.5 * window_s, side="right")
    c = [np.concatenate([[0.0], np.cumsum(v)]) for v in (np.ones_like(t), t, altitude, t * t, t * altitude)]
    n, st, sh, stt, sth = (ci[hi] - ci[lo] for ci in c)
    den = n * stt - st * st
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (n * sth - st * sh) / den
    return np.asarray(np.where((n >= 5) & (den > 0), -slope, np.nan), dtype=float)


def _segments(t: Array, max_gap_s: float) -> list[tuple[int, int]]:
    cuts = np.flatnonzero(np.diff(t) > max_gap_s) + 1
    edges = [0, *cuts.tolist(), t.size]
    return [(a, b) for a, b in itertools.pairwise(edges) if b > a]


def _state_time(states: list[tuple[float, str]], names: tuple[str, ...], after: float) -> float | None:
    return next((t for t, s in states if s in names and t >= after), None)


def _two_levels(t: Array, v: Array) -> tuple[float, float, float] | None:
    """(split stamp, mean before, mean after) of the least-squares two-level fit of v(t)."""
    ok = np.isfinite(v)
    t, v = t[ok], v[ok]
    if v.size < 20:
        return None
    c1, c2 = np.cumsum(v), np.cumsum(v * v)
    k = np.arange(5, v.size - 5)
    n1, n2 = k.astype(float), (v.size - k).astype(float)
    s1, s2 = c1[k - 1], c1[-1] - c1[k - 1]
    cost = (c2[k - 1] - s1 * s1 / n1) + (c2[-1] - c2[k - 1] - s2 * s2 / n2)
    j = int(np.argmin(cost))
    return float(t[k[j]]), float(s1[j] / n1[j]), float(s2[j] / n2[j])


@dataclass(frozen=True)
class PhaseOptions:
    max_gap_s: float = 2.0
    min_climb_m: float = 30.0
    min_rate_ratio: float = 1.5
    steady_tolerance: float = 0.2
    settle_s: float = 1.5
    landing_margin_m: float = 3.0
    still_window_s: float = 1.0  # window of the still mask given (core.sensors.still.StillCriteria)


def detect_phases(t: Array, pressure: Array, *, states: list[tuple[float, str]] | None = None,
                  imu_t: Array | None = None, accel: Array | None = None,
                  still_mask: NDArray[np.bool_] | None = None, options: PhaseOptions | None = None) -> Flight:
    """Phases of a log (see the module docstring): barometer stamps (s) and pressures (Pa), the
    logger's (stamp, state) changes, IMU stamps and specific force (m/s^2, (N, 3)) for the
    deployment shock, a still mask on the barometer stamps (:mod:`.still`)."""
    o = options or PhaseOptions()
    states = states or []
    flight = Flight(phases=[])
    segs = _segments(t, o.max_gap_s)
    h_all = running_median(t, atmosphere.altitude_from_pressure(np.clip(pressure, 1000.0, 113000.0)), 0.5)
    a, b = max(segs, key=lambda s: float(np.ptp(h_all[s[0]:s[1]])) + 1e-9 * (s[1] - s[0]))
    for s0, s1 in segs:
        if (s0, s1) != (a, b):
            flight.phases.append(Phase("far_segment", float(t[s0]), float(t[s1 - 1])))
    ts, h = t[a:b], h_all[a:b]
    still = np.zeros(ts.size, dtype=bool) if still_mask is None else still_mask[a:b]
    v = reference_descent_rate(ts, h)
    k_top = int(np.argmax(h))
    climbed = float(h[k_top] - np.min(h[:k_top + 1]))
    t_apogee = _state_time(states, APOGEE_STATES, float(ts[0]))
    if climbed >= o.min_climb_m or t_apogee is not None:
        start = float(ts[k_top]) if t_apogee is None else t_apogee
        flight.events["apogee"] = start
        flight.how["apogee"] = (f"highest barometric altitude ({climbed:.0f} m climbed)" if t_apogee is None
                                else "the logger's state (drogue / F)")
        pad = float(np.median(h[ts <= ts[0] + 1.0]))
        k_launch = int(np.flatnonzero(h > pad + 10.0)[0]) if np.any(h > pad + 10.0) else k_top
        before = np.flatnonzero(still[:k_launch])  # the pad: still before the climb (not apogee)
        if before.size:
            flight.phases.append(Phase("still", float(ts[before[0]]), float(ts[before[-1]])))
        flight.phases.append(Phase("ascent", float(ts[before[-1]] if before.size else ts[0]), start))
    else:
        moving = np.flatnonzero(~still)  # the still mask's centred window ends half a window early
        start = float(ts[moving[0]]) if moving.size else float(ts[-1])
        if moving.size and moving[0] > 0:
            start = min(start + 0.5 * o.still_window_s, float(ts[-1]))
        if start > ts[0]:
            flight.phases.append(Phase("still", float(ts[0]), start))
            flight.events["release"] = start
            flight.how["release"] = "end of the still stretch"
    end = float(ts[-1])
    tail = ts >= end - 2.0
    if np.nanmedian(np.abs(v[tail])) < 1.0 and end - start > 5.0:
        ground = float(np.median(h[tail]))
        after = np.flatnonzero((ts > start) & (h <= ground + o.landing_margin_m))
        if after.size:
            end = float(ts[after[0]])
            flight.events["landing"] = end
            flight.how["landing"] = f"altitude within {o.landing_margin_m:g} m of the final {ground:.0f} m"
    _canopies(flight, ts, h, v, start, end, states, imu_t, accel, o)
    if "landing" in flight.events:
        flight.phases.append(Phase("landed", end, float(ts[-1])))
    return flight


def _steady_start(ts: Array, v_eas: Array, t0: float, t1: float, level: float, o: PhaseOptions) -> float | None:
    sel = (ts >= t0) & (ts <= t1) & (np.abs(v_eas - level) <= o.steady_tolerance * level)
    k = np.flatnonzero(sel)
    return None if k.size == 0 else float(ts[k[0]]) + o.settle_s


def _canopies(flight: Flight, ts: Array, h: Array, v: Array, start: float, end: float,
              states: list[tuple[float, str]], imu_t: Array | None, accel: Array | None,
              o: PhaseOptions) -> None:
    rho = atmosphere.density_clamped(h)
    v_eas = v * np.sqrt(rho / float(np.median(rho)))
    span = (ts >= start + 3.0) & (ts <= end - 1.0)
    fit = _two_levels(ts[span], v_eas[span])
    t_main = _state_time(states, MAIN_STATES, start)
    if t_main is None and fit is not None and fit[1] > o.min_rate_ratio * max(fit[2], 0.1) and fit[1] - fit[2] > 3.0:
        t_main = fit[0]
        flight.how["main_deployment"] = (f"two-level fit of the descent rate ({fit[1]:.1f} -> {fit[2]:.1f} m/s "
                                         "equivalent)")
        if imu_t is not None and accel is not None and imu_t.size:
            near = (imu_t >= t_main - 5.0) & (imu_t <= t_main + 1.0)
            if np.any(near):
                k = np.flatnonzero(near)[int(np.argmax(np.linalg.norm(accel[near], axis=1)))]
                t_main = float(imu_t[k])
                flight.how["main_deployment"] += "; instant: the IMU's largest shock before it"
        if imu_t is None:  # the change of the 3 s derivative lags the opening
            k = np.flatnonzero((ts <= t_main) & (ts >= t_main - 5.0) & (v_eas >= fit[1] - 0.2 * (fit[1] - fit[2])))
            t_main = float(ts[k[-1]]) if k.size else t_main
    elif t_main is not None:
        flight.how["main_deployment"] = "the logger's state (main)"
    if t_main is None or not start < t_main < end:
        level = float(np.nanmedian(v_eas[(ts >= 0.5 * (start + end)) & (ts <= end)]))
        t0 = _steady_start(ts, v_eas, start, end, level, o) if "apogee" in flight.events else start
        t1 = end - (1.0 if "landing" in flight.events else 0.0)
        flight.phases.append(Phase("descent", start, end, None if t0 is None else (t0, t1)))
        return
    flight.events["main_deployment"] = t_main
    drogue_level = float(np.nanmedian(v_eas[(ts >= 0.5 * (start + t_main)) & (ts < t_main - 1.0)]))
    main_level = float(np.nanmedian(v_eas[(ts >= 0.5 * (t_main + end)) & (ts <= end)]))
    d0 = _steady_start(ts, v_eas, start, t_main, drogue_level, o)
    m0 = _steady_start(ts, v_eas, t_main + o.settle_s, end, main_level, o)
    flight.phases.append(Phase("drogue", start, t_main, None if d0 is None or d0 >= t_main - 1.0
                               else (d0, t_main - 0.5)))
    m1 = end - (1.0 if "landing" in flight.events else 0.0)
    flight.phases.append(Phase("main", t_main, end, None if m0 is None or m0 >= m1 else (m0, m1)))
