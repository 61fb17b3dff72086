"""Descent statistics of one offline run: descent rate, its sea-level equivalent, tilt, alpha.

Taken over the estimates after the convergence time (measured from the first estimate, as the
RMS figures of ``offline.summarize``):

* ``descent_rate_mps``: mean, median, std of the estimated descent rate (m/s, positive down);
* ``sea_level_descent_rate_mps``: the same for the equivalent sea-level rate of descent
  V_e = V sqrt(rho(h) / rho_0), rho from the standard atmosphere (``core.model.atmosphere``) at the
  estimated altitude h of the model origin O, rho_0 its sea-level density. Parachute test reports
  normalise to it: at the terminal rate drag balances weight, so V sqrt(rho) is constant and V_e is
  the rate the same system would fall at on a sea-level drop;
* ``tilt_deg``: the pitch angle theta (deg from the vertical): mean |theta|, RMS, max |theta|;
* ``alpha_deg``: the angle of attack of the canopy reference point (deg): mean, std, max |alpha|;
  tilt and alpha are NaN for a run without attitude states (``baro_only`` mode);
* ``altitude_mean_m``: mean estimated altitude of O (m MSL), where the stability margins of the
  campaign table are evaluated.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.evaluation.offline import OfflineResult
from parachute_ros.core.model import atmosphere

Array = NDArray[np.float64]
RHO0 = float(atmosphere.density(0.0))  # kg/m^3, standard sea-level density


def sea_level_rate(descent_rate_mps: Array, altitude_m: Array) -> Array:
    """Equivalent sea-level rate of descent V sqrt(rho(h)/rho_0) (m/s); h in m MSL (clamped to the
    atmosphere table's range; NaN where h is not finite)."""
    h = np.asarray(altitude_m, dtype=float)
    rho = np.where(np.isfinite(h), atmosphere.density_clamped(h), math.nan)
    out: Array = np.asarray(descent_rate_mps, dtype=float) * np.sqrt(rho / RHO0)
    return out


def _moments(x: Array) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": math.nan, "median": math.nan, "std": math.nan}
    return {"mean": float(np.mean(x)), "median": float(np.median(x)), "std": float(np.std(x))}


def _abs_stats(x: Array, *, signed: bool) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        keys = ("mean", "std", "max_abs") if signed else ("mean_abs", "rms", "max_abs")
        return dict.fromkeys(keys, math.nan)
    if signed:
        return {"mean": float(np.mean(x)), "std": float(np.std(x)), "max_abs": float(np.max(np.abs(x)))}
    return {"mean_abs": float(np.mean(np.abs(x))), "rms": float(np.sqrt(np.mean(x * x))),
            "max_abs": float(np.max(np.abs(x)))}


def descent_statistics(res: OfflineResult, *, convergence_time_s: float = 5.0,
                       attitude: bool = True) -> dict[str, Any]:
    """The ``descent`` block of an estimate summary (see the module docstring); ``attitude``
    False: the run has no attitude states (tilt and alpha NaN)."""
    t = res.t
    sel = t >= t[0] + convergence_time_s if t.size else np.zeros(0, dtype=bool)
    c = {k: res.columns[k][sel] for k in ("descent_rate", "altitude", "theta", "alpha")}
    if not attitude:
        c["theta"] = c["alpha"] = np.full(c["theta"].shape, math.nan)
    deg = math.degrees(1.0)
    alt = c["altitude"][np.isfinite(c["altitude"])]
    return {
        "estimates": int(np.count_nonzero(sel)),
        "descent_rate_mps": _moments(c["descent_rate"]),
        "sea_level_descent_rate_mps": _moments(sea_level_rate(c["descent_rate"], c["altitude"])),
        "altitude_mean_m": float(np.mean(alt)) if alt.size else math.nan,
        # the tilt of the axis from the downward vertical, 0..180 deg: theta wrapped (a filter whose
        # pitch went round, e.g. on a tumbling section, carries theta beyond +-pi)
        "tilt_deg": _abs_stats(np.abs(np.remainder(c["theta"] + math.pi, 2.0 * math.pi) - math.pi) * deg,
                               signed=False),
        "alpha_deg": _abs_stats(c["alpha"] * deg, signed=True),
    }
