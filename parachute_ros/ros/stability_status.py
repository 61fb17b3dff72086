"""Diagnostics of ``stability_margins`` from ``StabilityResult.to_json_dict()``.

Everything published comes from the JSON object that ``parachute-ros stability --json`` prints
(:func:`parachute_ros.core.stability.margins.analyze` ... ``to_json_dict()``), so the node and the CLI
agree by construction; nothing is recomputed here. The typed message is built in
:mod:`.margins_message`.
"""

from __future__ import annotations

import math
from typing import Any

from parachute_ros.ros.diagnostics import ERROR, OK, WARN, Status


def margin_status(name: str, j: dict[str, Any] | None, thresholds: dict[str, float], *,
                  error: str | None = None) -> Status:
    st = Status(name)
    if error is not None:
        st.report(ERROR, error)
        return st
    if j is None:
        st.report(WARN, "no result yet: waiting for the estimate topic")
        return st
    ev = j["eigenvalues"]
    growth = max(z[0] for z in ev)
    st.add("altitude (m)", j["altitude_m"])
    st.add("V0 (m/s)", j["equilibrium"]["V0"])
    st.add("density (kg/m^3)", j["derived"]["rho"])
    for i, (re, im) in enumerate(ev):
        st.add(f"root {i} real (1/s)", re)
        st.add(f"root {i} imag (rad/s)", im)
    st.add("largest real part (1/s)", growth)
    for key in ("damping_ratio", "damping_rate", "frequency_rad_s", "period_s", "critical_CN_alpha",
                "critical_CN_alpha_upper", "stable", "eigenvalue_source", "time_lag_s", "pade_order"):
        st.add(key, "none" if j[key] is None else j[key])
    st.add("CN_alpha (1/rad)", j["derived"]["CN_alpha"])
    rh = j["routh_hurwitz"]
    st.add("routh_hurwitz.stable", rh["stable"])
    st.add("routh_hurwitz.polynomial", rh["polynomial"])
    for key, value in rh["margins"].items():
        st.add(f"routh_hurwitz.{key}", "none" if value is None else value)
    if growth > thresholds["growth_rate_error_per_s"]:
        st.report(ERROR, _growth_text(growth, j))
    elif growth > thresholds["growth_rate_warn_per_s"]:
        st.report(WARN, _growth_text(growth, j))
    zeta = j["damping_ratio"]
    if zeta is not None and zeta < thresholds["damping_ratio_warn"]:
        st.report(WARN, f"damping ratio {zeta:.3g} < {thresholds['damping_ratio_warn']:g}")
    cn, crit = j["derived"]["CN_alpha"], j["critical_CN_alpha"]
    if crit is None:
        st.report(WARN, "no dCN/dalpha up to the search limit stabilises the pitch motion")
    elif cn - crit < thresholds["cn_alpha_margin_warn"]:
        st.report(WARN, f"dCN/dalpha margin {cn - crit:.3g} /rad (slope {cn:.3g}, critical {crit:.3g})")
    if st.level == OK:
        period = j["period_s"]
        st.message = (f"stable: largest real part {growth:.3g} 1/s"
                      + (f", damping ratio {zeta:.3g}, period {period:.3g} s" if zeta is not None else ""))
    return st


def _growth_text(growth: float, j: dict[str, Any]) -> str:
    period = j["period_s"]
    return (f"pitch motion unstable: grows at {growth:.3g} 1/s (amplitude doubles in "
            f"{math.log(2.0) / growth:.2g} s)" + (f", period {period:.3g} s" if period else ""))
