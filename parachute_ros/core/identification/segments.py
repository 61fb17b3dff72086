"""tau per segment of the pitch oscillation (the paper's open question: does the lag depend on
the amplitude and frequency of the oscillation?).

The pitch estimate of the identified fit is cut into segments of ``periods`` oscillation
periods each (between upward zero crossings of the pitch rate, from ``skip_s`` after the first
estimate until the amplitude falls below ``min_amplitude_deg``). On each segment a fresh filter
runs from ``warmup_s`` before it and tau alone is identified (the other parameters at the
whole-bag estimate), with its Fisher standard error. The answer is a chi-square test of one
common tau over the identifiable segments.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from parachute_ros.core.identification.fisher import analyze_information, information
from parachute_ros.core.identification.fit import DIFF_STEP
from parachute_ros.core.identification.likelihood import Criterion, decimate
from parachute_ros.core.identification.pool import Workers, locked
from parachute_ros.core.identification.scoring import minimize
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import SampleSeries

Array = NDArray[np.float64]


def segment_bounds(t: Array, theta: Array, q: Array, *, skip_s: float, periods: int,
                   min_amplitude_deg: float) -> list[tuple[float, float]]:
    """(t0, t1) of the segments, s in the clock of ``t``."""
    sel = t >= t[0] + skip_s
    ts, qs = t[sel], q[sel]
    up = np.flatnonzero((qs[:-1] < 0.0) & (qs[1:] >= 0.0))
    crossings = ts[up]
    out = []
    for i in range(0, crossings.size - periods, periods):
        a, b = float(crossings[i]), float(crossings[i + periods])
        m = (t >= a) & (t <= b)
        amp = 0.5 * float(np.ptp(theta[m])) if np.any(m) else 0.0
        if math.degrees(amp) < min_amplitude_deg:
            break
        out.append((a, b))
    return out


def tau_per_segment(series: SampleSeries, system: System, ident: Any, *,
                    periods: int = 2, min_amplitude_deg: float = 0.3, warmup_s: float = 1.0,
                    max_segments: int = 6, progress: Callable[[str], None] | None = None,
                    workers: int | None = None) -> dict[str, Any]:
    """tau per segment (module docstring); ``workers``: threads of each segment's fit
    (:mod:`.pool`; the result does not depend on them)."""
    with Workers(workers) as pool:
        return _tau_per_segment(series, system, ident, periods=periods, min_amplitude_deg=min_amplitude_deg,
                                warmup_s=warmup_s, max_segments=max_segments, progress=locked(progress),
                                pool=pool)


def _tau_per_segment(series: SampleSeries, system: System, ident: Any, *, periods: int,
                     min_amplitude_deg: float, warmup_s: float, max_segments: int,
                     progress: Callable[[str], None] | None, pool: Workers) -> dict[str, Any]:
    crit0 = ident.extra["criterion"]
    _, _, evs = crit0.residuals(ident.values)
    cols = evs[0].result.columns
    t = cols["t"]
    bounds = segment_bounds(t, cols["theta"], cols["q"], skip_s=crit0.skip_s, periods=periods,
                            min_amplitude_deg=min_amplitude_deg)[:max_segments]
    dec = decimate(series, ident.decimation)
    fcfg = crit0.cfg  # the whole fit's filter settings and noise (identification_config)
    fixed = dict(ident.values)
    rows = []
    for a, b in bounds:
        st = dec.t
        part = dec.select((st >= a - warmup_s) & (st <= b))
        crit = Criterion(system, fcfg, [part], ("tau",), skip_s=warmup_s)

        def fun(x: Array, crit: Criterion = crit) -> tuple[Array, Array]:
            e, w, _ = crit.residuals({**fixed, "tau": float(x[0])})
            if progress:
                progress("tau per segment")
            return e, w

        sol = minimize(fun, np.array([max(fixed["tau"], 0.02)]), np.array([0.0]), np.array([1.5]),
                       step=DIFF_STEP, max_iterations=10, workers=pool)
        e, w = sol.fun, sol.weights
        F = information(sol.jac, w)
        fi = analyze_information(("tau",), F, {"tau": float(sol.x[0])},
                                 scale=max(1.0, float(e @ e) / float(np.sum(w))))
        m = (t >= a) & (t <= b)
        rows.append({"t0": a - float(t[0]), "t1": b - float(t[0]),
                     "amplitude_deg": math.degrees(0.5 * float(np.ptp(cols["theta"][m]))),
                     "frequency_rad_s": 2.0 * math.pi * periods / (b - a),
                     "tau": float(sol.x[0]) if fi.identifiable["tau"] else None,
                     "std": fi.std["tau"] if fi.identifiable["tau"] else None,
                     "identifiable": fi.identifiable["tau"], "reason": fi.reasons.get("tau", "")})
    return {"segments": rows, "periods_per_segment": periods, "answer": answer(rows)}


def answer(rows: list[dict[str, Any]]) -> str:
    ok = [r for r in rows if r["identifiable"] and r["std"]]
    if len(ok) < 2:
        return (f"{len(ok)} segment(s) with an identifiable tau (of {len(rows)}): the bag cannot "
                "tell whether tau depends on the oscillation amplitude or frequency")
    tau = np.array([r["tau"] for r in ok])
    sd = np.array([r["std"] for r in ok])
    w = 1.0 / sd**2
    mean = float(np.sum(w * tau) / np.sum(w))
    x2 = float(np.sum(((tau - mean) / sd) ** 2))
    p = float(chi2.sf(x2, len(ok) - 1))
    amp = [r["amplitude_deg"] for r in ok]
    freq = [r["frequency_rad_s"] for r in ok]
    span = (f"amplitudes {min(amp):.2f}-{max(amp):.2f} deg, frequencies {min(freq):.2f}-"
            f"{max(freq):.2f} rad/s")
    if p >= 0.05:
        return (f"one constant tau = {mean:.3f} s explains all {len(ok)} segments ({span}; chi-square "
                f"{x2:.2f} on {len(ok) - 1} dof, p = {p:.2f}): no dependence on amplitude or "
                "frequency is detectable in this bag")
    return (f"tau differs between segments ({span}; chi-square {x2:.2f} on {len(ok) - 1} dof, "
            f"p = {p:.2g}; weighted mean {mean:.3f} s): the lag depends on the oscillation in this bag "
            "(or the model misses something that the lag absorbs)")
