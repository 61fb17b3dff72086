"""One row of the campaign table per (bag, phase), and the worker task that makes a bag's rows.

Columns (:data:`COLUMNS`; NaN where a figure does not apply, e.g. NEES on a bag without truth;
counts are None in the row of a phase that failed):

* key: ``bag`` (path as written), ``phase``, ``system`` (name), ``mode``, ``start_s``, ``end_s``
  (the window, s after the bag's first sample; NaN: open), ``error`` (empty when the phase ran);
* ``estimates`` and per sensor ``samples_*``, ``rejected_*``; ``resets``, ``repairs``;
* descent (:mod:`.statistics`, after the convergence time): ``descent_rate_{mean,median,std}_mps``,
  ``sea_level_descent_rate_{mean,median,std}_mps`` (V sqrt(rho/rho_0)), ``altitude_mean_m``,
  ``tilt_{mean_abs,rms,max_abs}_deg``, ``alpha_{mean,std,max_abs}_deg``;
* consistency: ``nis_in_band_*`` per sensor, ``nees_in_band``, ``nees_given_draws_in_band``
  (synthetic bags), ``rms_pitch_deg``, ``rms_descent_rate_mps`` (against truth),
  ``reference_median_abs_diff_mps`` (against a logger's own speed estimate);
* the phase system's linear stability at ``altitude_mean_m`` (``core.stability.analyze``):
  ``stable`` (1/0), ``damping_ratio``, ``period_s``, ``cn_alpha`` (1/rad, at the trim),
  ``critical_cn_alpha`` (1/rad, lower end of the stable interval) and
  ``cn_alpha_margin = cn_alpha - critical_cn_alpha``.
"""

from __future__ import annotations

import math
import time
from typing import Any

from parachute_ros.campaign.bag_estimate import EstimateOptions, estimate_bag
from parachute_ros.campaign.manifest import BagSpec, PhaseSpec
from parachute_ros.core.estimation.health import SENSORS
from parachute_ros.core.stability.margins import analyze

KEY = ("bag", "phase", "system", "mode", "start_s", "end_s", "error")
COUNTS = ("estimates", *(f"samples_{s}" for s in SENSORS), *(f"rejected_{s}" for s in SENSORS), "resets", "repairs")
DESCENT = (
    *(f"descent_rate_{k}_mps" for k in ("mean", "median", "std")),
    *(f"sea_level_descent_rate_{k}_mps" for k in ("mean", "median", "std")),
    "altitude_mean_m", "tilt_mean_abs_deg", "tilt_rms_deg", "tilt_max_abs_deg",
    "alpha_mean_deg", "alpha_std_deg", "alpha_max_abs_deg",
)
CONSISTENCY = (*(f"nis_in_band_{s}" for s in SENSORS), "nees_in_band", "nees_given_draws_in_band",
               "rms_pitch_deg", "rms_descent_rate_mps", "reference_median_abs_diff_mps")
STABILITY = ("stable", "damping_ratio", "period_s", "cn_alpha", "critical_cn_alpha", "cn_alpha_margin")
COLUMNS = (*KEY, *COUNTS, *DESCENT, *CONSISTENCY, *STABILITY)
TEXT = frozenset(("bag", "phase", "system", "mode", "error"))
INTEGER = frozenset(COUNTS)


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def empty_row(spec: BagSpec, phase: PhaseSpec, error: str = "") -> dict[str, Any]:
    row: dict[str, Any] = {c: "" if c in TEXT else None if c in INTEGER else math.nan for c in COLUMNS}
    row.update(bag=spec.label, phase=phase.name, system=phase.system.name, mode=spec.mode,
               start_s=_num(phase.start_s), end_s=_num(phase.end_s), error=error)
    return row


def stability_columns(phase: PhaseSpec, altitude_m: float) -> dict[str, float]:
    """The STABILITY columns at ``altitude_m`` (all NaN when it is not finite)."""
    if not math.isfinite(altitude_m):
        return dict.fromkeys(STABILITY, math.nan)
    r = analyze(phase.system, altitude_m=altitude_m)
    crit = _num(r.critical_cn_alpha)
    cn = float(r.derived.CN_alpha)
    return {"stable": float(r.stable), "damping_ratio": _num(r.mode.damping_ratio if r.mode else None),
            "period_s": _num(r.mode.period_s if r.mode else None), "cn_alpha": cn,
            "critical_cn_alpha": crit, "cn_alpha_margin": cn - crit}


def summary_row(spec: BagSpec, phase: PhaseSpec, s: dict[str, Any]) -> dict[str, Any]:
    """The row of one phase from its estimate summary (``bag_estimate.estimate_bag``)."""
    row = empty_row(spec, phase)
    row.update(mode=s["mode"], estimates=int(s["estimates"]), resets=int(s["resets"]), repairs=int(s["repairs"]))
    for sensor in SENSORS:
        row[f"samples_{sensor}"] = int(s["samples"].get(sensor, 0))
        row[f"rejected_{sensor}"] = int(s["rejected"].get(sensor, 0))
        row[f"nis_in_band_{sensor}"] = _num(s["nis_in_band_fraction"].get(sensor))
    d = s["descent"]
    for stat in ("mean", "median", "std"):
        row[f"descent_rate_{stat}_mps"] = d["descent_rate_mps"][stat]
        row[f"sea_level_descent_rate_{stat}_mps"] = d["sea_level_descent_rate_mps"][stat]
    row["altitude_mean_m"] = d["altitude_mean_m"]
    for stat in ("mean_abs", "rms", "max_abs"):
        row[f"tilt_{stat}_deg"] = d["tilt_deg"][stat]
    for stat in ("mean", "std", "max_abs"):
        row[f"alpha_{stat}_deg"] = d["alpha_deg"][stat]
    row["nees_in_band"] = _num(s.get("nees_in_band_fraction"))
    row["nees_given_draws_in_band"] = _num(s.get("nees_given_sensor_draws_in_band_fraction"))
    rms = s.get("rms", {})
    row["rms_pitch_deg"] = _num(rms.get("pitch_deg"))
    row["rms_descent_rate_mps"] = _num(rms.get("descent_rate_mps"))
    row["reference_median_abs_diff_mps"] = _num(s.get("reference", {}).get("median_abs_diff_mps"))
    row.update(stability_columns(phase, row["altitude_mean_m"]))
    return {k: float(v) if isinstance(v, float) else v for k, v in row.items()}


def error_text(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"


def run_bag(spec: BagSpec) -> dict[str, Any]:
    """The worker task: every phase of one bag -> {"rows": [...], "seconds": wall time,
    "cpu_seconds": CPU time of the worker process}. A phase that raises gives a row with
    ``error`` set; the other phases still run."""
    t_start, c_start = time.perf_counter(), time.process_time()
    rows = []
    for phase in spec.phases:
        try:
            options = EstimateOptions(config=spec.config, params=spec.params, mode=spec.mode,
                                      start_s=phase.start_s, end_s=phase.end_s,
                                      convergence_time_s=spec.convergence_time_s)
            run = estimate_bag(spec.path, phase.system, options)
            rows.append(summary_row(spec, phase, run.summary))
        except Exception as err:  # a bad bag is reported in its row, never stops the campaign
            rows.append(empty_row(spec, phase, error_text(err)))
    return {"rows": rows, "seconds": time.perf_counter() - t_start, "cpu_seconds": time.process_time() - c_start}
