"""The steady descent rate of the identified system against the one the barometer measured.

The drag area the fit identifies (CT0, :mod:`.parameters`) sets the steady descent rate
V0 = sqrt(2 m g / (rho (A CT0 + CdS_store))) (docs/model.md, section 2.6 "Steady descent"; the
speed of the trim, :func:`parachute_ros.core.stability.linearize.find_trim`, which is the descent
rate when the trim is at alpha = 0; a gliding trim descends slower than its speed, and the check
reports its angle). The check compares it for the identified and the nominal system, at the mean
ISA altitude of the fitted pressures, with the median of the 3 s barometric-derivative descent
rate (:func:`parachute_ros.core.evaluation.phased.descent_reference`) over the same samples, and
with their mean rate (the least-squares slope of the ISA altitude over time, series by series,
weighted by their durations): the drag area sets the mean rate of altitude loss; the median of
the 3 s derivatives is the reference the estimators are judged by and is robust to pressure
spikes, but a port error skewed by the flow shifts it (jackpot_launch_4's drogue: median 25.9,
mean 25.0 m/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from parachute_ros.core.evaluation.phased import descent_reference
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, SampleSeries
from parachute_ros.core.stability.linearize import find_trim


def descent_check(series: Sequence[SampleSeries], nominal: System, identified: System, *,
                  skip_s: float = 0.0) -> dict[str, Any] | None:
    """``{altitude_m, measured_mps, mean_rate_mps, identified_mps, nominal_mps, identified_error,
    nominal_error, identified_error_mean_rate, trim_alpha_deg}`` (rates m/s down; errors relative
    to the measured median rate, or to the mean rate) from the barometer samples of every series
    ``skip_s`` (s) after its first sample; None without them."""
    rates, pressures, slopes, spans = [], [], [], []
    for s in series:
        rows = s.index[s.kind == BAROMETER]  # the series' own barometer samples (a window selects rows)
        t, p = s.baro.t[rows], s.baro.pressure_pa[rows]
        if t.size < 5:
            continue
        keep = t >= t[0] + skip_s
        ref = descent_reference(t, p)[keep]
        rates.append(ref[np.isfinite(ref)])
        pressures.append(p[keep])
        tk, hk = t[keep], atmosphere.altitude_from_pressure(p[keep])
        if tk.size >= 5 and tk[-1] > tk[0]:
            slopes.append(-float(np.polyfit(tk - tk[0], hk, 1)[0]))
            spans.append(float(tk[-1] - tk[0]))
    measured = np.concatenate(rates) if rates else np.zeros(0)
    if not measured.size:
        return None
    altitude = float(np.mean(atmosphere.altitude_from_pressure(np.concatenate(pressures))))
    v = float(np.median(measured))
    trim = find_trim(identified, altitude_m=altitude)
    v_id, v_nom = trim.V0, find_trim(nominal, altitude_m=altitude).V0
    mean = float(np.average(slopes, weights=spans)) if slopes else math.nan
    return {"altitude_m": altitude, "measured_mps": v, "mean_rate_mps": mean, "identified_mps": v_id,
            "nominal_mps": v_nom,
            "identified_error": (v_id - v) / v if v > 0.0 else math.nan,
            "nominal_error": (v_nom - v) / v if v > 0.0 else math.nan,
            "identified_error_mean_rate": (v_id - mean) / mean if mean > 0.0 else math.nan,
            "trim_alpha_deg": math.degrees(trim.alpha_rad)}
