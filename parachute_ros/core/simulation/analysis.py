"""Post-processing of simulated (or estimated) time series: steady speed, period, damping.

* steady descent speed: mean descent rate over the last ``steady_fraction`` of the run;
* oscillation period: median spacing of successive maxima of theta(t);
* logarithmic decrement: median of ln(A_i / A_{i+1}) over successive maxima, A measured from the
  mean pitch of the analysed window (positive: decaying, 0: limit cycle, negative: growing);
* damping ratio from the decrement, zeta = d / sqrt(4 pi^2 + d^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.model.system import Derived, System

Array = NDArray[np.float64]


class _Series(Protocol):
    derived: Derived
    system: System

    def __getitem__(self, name: str) -> Array: ...


@dataclass(frozen=True)
class Oscillation:
    period_s: float
    log_decrement: float
    damping_ratio: float
    peaks: int
    amplitude_deg: float  # last peak amplitude about the mean


@dataclass(frozen=True)
class Summary:
    name: str
    V0_mps: float
    steady_descent_mps: float
    oscillation: Oscillation
    max_pitch_deg: float
    duration_s: float

    def row(self) -> dict[str, float | str]:
        o = self.oscillation
        return {"system": self.name, "V0_mps": self.V0_mps, "steady_descent_mps": self.steady_descent_mps,
                "period_s": o.period_s, "log_decrement": o.log_decrement,
                "damping_ratio": o.damping_ratio, "final_amplitude_deg": o.amplitude_deg,
                "max_pitch_deg": self.max_pitch_deg}

    def table(self) -> str:
        return format_table([self.row()])


def oscillation(t: Array, theta: Array, *, start_s: float = 2.0) -> Oscillation:
    """Period and logarithmic decrement of theta(t) after ``start_s``."""
    sel = t >= min(start_s, float(t[-1]) / 2)
    tt, th = t[sel], theta[sel]
    nan = float("nan")
    if tt.size < 5:
        return Oscillation(nan, nan, nan, 0, nan)
    centre = float(np.mean(th[tt >= tt[0] + 0.5 * (tt[-1] - tt[0])]))
    x = th - centre
    scale = float(np.max(np.abs(x))) if x.size else 0.0
    if scale < 1e-9:
        return Oscillation(nan, nan, nan, 0, 0.0)
    from scipy.signal import find_peaks  # here: scipy.signal takes ~1 s to import

    idx, _ = find_peaks(x, prominence=1e-3 * scale)
    idx = idx[x[idx] > 0]
    if idx.size < 2:
        return Oscillation(nan, nan, nan, int(idx.size), math.degrees(float(np.max(np.abs(x[-10:])))))
    times, amps = tt[idx], x[idx]
    period = float(np.median(np.diff(times)))
    ratios = amps[:-1] / amps[1:]
    dec = float(np.median(np.log(ratios[ratios > 0]))) if np.any(ratios > 0) else nan
    zeta = dec / math.sqrt(4 * math.pi**2 + dec**2) if math.isfinite(dec) else nan
    return Oscillation(period, dec, zeta, int(idx.size), math.degrees(float(amps[-1])))


def summarize(result: _Series, *, steady_fraction: float = 0.2) -> Summary:
    t = result["t"]
    n0 = int(len(t) * (1 - steady_fraction))
    return Summary(
        name=result.system.name,
        V0_mps=result.derived.V0,
        steady_descent_mps=float(np.mean(result["descent_rate"][n0:])),
        oscillation=oscillation(t, result["theta"]),
        max_pitch_deg=math.degrees(float(np.max(np.abs(result["theta"])))),
        duration_s=float(t[-1] - t[0]),
    )


def format_table(rows: list[dict[str, float | str]]) -> str:
    """Plain fixed-width table (numbers with 4 significant digits, NaN as '-')."""
    if not rows:
        return ""
    keys = list(rows[0])

    def cell(v: float | str) -> str:
        if isinstance(v, str):
            return v
        return "-" if not math.isfinite(v) else f"{v:.4g}"

    cells = [[cell(r[k]) for k in keys] for r in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    lines = ["  ".join(k.rjust(w) for k, w in zip(keys, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines.extend("  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells)
    return "\n".join(lines)
