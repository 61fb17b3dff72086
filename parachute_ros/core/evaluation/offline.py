"""Offline estimation: a stream of samples -> estimate columns, baseline columns, summary.

``run_offline`` feeds every sample to a :class:`DescentEstimator` and to the model-free
:class:`BaselineEstimator`. ``summarize`` compares both with truth (when given) after the
convergence time, measured from the first estimate:

* ``rms``: pitch, angle of attack, descent rate, lateral velocity (and altitude, u, w, q);
* ``nees_in_band_fraction``: fraction of samples whose NEES over (theta, u, w, q) lies in the
  two-sided 95 % chi-square band (4 dof). The altitude is left out: its error is dominated by
  the barometer offset, one unobservable draw per run, so its per-sample NEES is not
  chi-square distributed within one run (``nees_with_altitude_in_band_fraction`` gives the
  5-state figure as well);
* ``nis_in_band_fraction``: per sensor, the fraction of innovations in the 95 % band;
* ``rejected`` / ``samples``: per sensor counts (``before_init`` waits and samples of the still
  state are not rejections);
* ``baseline.rms``: the baseline's pitch and descent-rate errors for comparison.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.estimation.health import DIMENSIONS, SENSORS
from parachute_ros.core.estimation.kernel import SENSOR_CODES
from parachute_ros.core.estimation.outputs import state_columns
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.estimation.stream import SOURCES, SeriesOutput, run_series
from parachute_ros.core.evaluation.baseline_series import NAMES as BASELINE_NAMES
from parachute_ros.core.evaluation.baseline_series import baseline_columns
from parachute_ros.core.evaluation.consistency import conditional_on_draws, fraction_in_band, nees
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.series import IMU, SampleSeries

Array = NDArray[np.float64]
KIN = ("altitude", "theta", "u", "w", "q")


@dataclass
class OfflineResult:
    columns: dict[str, Array]  # t, FIELDS, *_std, parameters, nis_<sensor> (nan if none)
    block: Array  # (N, m, m) covariance over block_names: KIN, then the draw states present
    block_names: tuple[str, ...]
    block_mean: Array  # (N, m) the estimates of block_names
    baseline: dict[str, Array]  # t, theta, theta_std, altitude, ..., descent_rate(_std)
    health: dict[str, Any]
    samples: dict[str, int] = field(default_factory=dict)  # per sensor

    @property
    def t(self) -> Array:
        return self.columns["t"]

    @property
    def covariance(self) -> Array:
        """(N, 5, 5) over KIN (a view of the block)."""
        return self.block[:, :5, :5]


def _collect(parts: list[tuple[SampleSeries, SeriesOutput]], layout: StateLayout, z_c: float
             ) -> tuple[dict[str, Array], Array, Array]:
    """Estimate columns (one row per estimate) of the parts' outputs, the kept covariance block
    (N, m, m) and its states' estimates (N, m) (the parts share one layout)."""
    sel = [(series.t[o.produced], o, o.produced) for series, o in parts]
    x = np.concatenate([o.x[m] for _, o, m in sel])
    pk = np.concatenate([o.pk[m] for _, o, m in sel])
    pd = np.concatenate([o.pd[m] for _, o, m in sel])
    nis = np.concatenate([o.nis[m] for _, o, m in sel])
    size = parts[0][1].sub.size
    block = pk.reshape(-1, size, size)
    cols = {"t": np.concatenate([t for t, _, _ in sel])}
    sub = parts[0][1].sub.tolist()
    i_wind = layout.optional("wind_up")
    cols.update(state_columns(x, block, pd, layout, z_c,
                              wind_column=None if i_wind is None else sub.index(i_wind)))
    for s in SENSORS:
        cols[f"nis_{s}"] = nis[:, SENSOR_CODES[s]]
    cols["accepted"] = np.concatenate([o.accepted[m] for _, o, m in sel]).astype(float)
    cols["still"] = np.concatenate([o.source[m] == SOURCES["still"] for _, o, m in sel]).astype(float)
    return cols, block, x[:, parts[0][1].sub]


def merge_health(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Counts of two estimators' health reports added (NIS statistics taken from ``b``)."""
    out = dict(b)
    out["samples"] = dict(Counter(a["samples"]) + Counter(b["samples"]))
    out["sample_rejections"] = {k: dict(Counter(a["sample_rejections"].get(k, {}))
                                        + Counter(v)) for k, v in b["sample_rejections"].items()}
    out["sensors"] = {}
    for name, s in b["sensors"].items():
        sa = a["sensors"][name]
        out["sensors"][name] = dict(s, accepted=s["accepted"] + sa["accepted"],
                                    rejected=dict(Counter(sa["rejected"]) + Counter(s["rejected"])))
    out["reset_reasons"] = dict(Counter(a["reset_reasons"]) + Counter(b["reset_reasons"]))
    for key in ("resets", "repairs", "initializations"):
        out[key] = a[key] + b[key]
    return out


def run_offline(samples: Iterable[ImuSample | BaroSample] | SampleSeries, system: System,
                cfg: EstimatorConfig, *, switches: Sequence[tuple[float, System]] = (),
                progress: Callable[[int], None] | None = None) -> OfflineResult:
    """Run the filter and the baseline over ``samples`` (in the given order, normally stamp
    order; columns from a bag, see :mod:`.series`, or sample objects).

    ``switches``: (stamp s, system) pairs; from the first sample at or after that stamp on a
    fresh filter and baseline run with the new system (a canopy change, e.g. drogue to main);
    counts are summed.
    """
    series = samples if isinstance(samples, SampleSeries) else SampleSeries.from_samples(samples)
    t = series.t
    bounds, systems = [0], [system]
    for when, new in sorted(switches, key=lambda sw: sw[0]):
        later = np.flatnonzero(t[bounds[-1]:] >= when)
        bounds.append(bounds[-1] + int(later[0]) if later.size else len(series))
        systems.append(new)
    bounds.append(len(series))
    done: dict[str, Any] | None = None
    parts: list[tuple[SampleSeries, SeriesOutput]] = []
    base: list[dict[str, Array]] = []
    est = DescentEstimator(system, cfg)
    for k, sys_k in enumerate(systems):
        if k > 0:
            h = est.health()
            done = h if done is None else merge_health(done, h)
            est = DescentEstimator(sys_k, cfg)
        part = series.part(bounds[k], bounds[k + 1])
        parts.append((part, run_series(est, part, progress=progress)))
        base.append(baseline_columns(part, sys_k, cfg))
    counts = dict.fromkeys(SENSORS, 0)
    imu = series.kind == IMU
    counts["accel"] = counts["gyro"] = int(np.count_nonzero(imu))
    counts["baro"] = int(np.count_nonzero(~imu))
    counts["orientation"] = int(np.count_nonzero(
        series.imu.orientation_cov[series.index[imu], 0] != -1.0))
    cols, block, block_mean = _collect(parts, est.layout, est.z_c)
    bcols = {n: np.concatenate([b[n] for b in base]) for n in BASELINE_NAMES}
    health = est.health() if done is None else merge_health(done, est.health())
    names = tuple(est.layout.names[i] for i in parts[0][1].sub)
    return OfflineResult(cols, block, names, block_mean, bcols, health, counts)


def _interp(t: Array, truth: dict[str, Array], name: str) -> Array:
    return np.interp(t, truth["t"], truth[name], left=np.nan, right=np.nan)


def _rms(x: Array) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def _forward_fill(t_src: Array, values: Array, t: Array) -> Array:
    """Latest value at or before each t (baseline outputs between their own samples)."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    out = np.where(idx >= 0, values[np.clip(idx, 0, None)], np.nan)
    return np.asarray(out, dtype=float)


def summarize(res: OfflineResult, truth: dict[str, Array] | None, *,
              convergence_time_s: float = 5.0, band_probability: float = 0.95,
              draws: Mapping[str, float | Array] | None = None) -> dict[str, Any]:
    h = res.health
    rejected = {s: sum(v for k, v in h["sensors"][s]["rejected"].items() if k not in ("before_init", "still"))
                for s in SENSORS}
    nis_frac = {}
    for s in SENSORS:
        v = res.columns[f"nis_{s}"] if res.t.size else np.zeros(0)
        nis_frac[s] = fraction_in_band(v, DIMENSIONS[s], band_probability)
    summary: dict[str, Any] = {
        "convergence_time_s": convergence_time_s,
        "estimates": int(res.t.size),
        "samples": dict(res.samples),
        "rejected": rejected,
        "rejected_by_reason": {s: h["sensors"][s]["rejected"] for s in SENSORS},
        "nis_in_band_fraction": nis_frac,
        "resets": h["resets"], "reset_reasons": h["reset_reasons"], "repairs": h["repairs"],
    }
    if truth is None or res.t.size == 0:
        return summary
    t = res.t
    sel = t >= t[0] + convergence_time_s
    err = {n: res.columns[n] - _interp(t, truth, n) for n in (*KIN, "alpha", "descent_rate",
                                                                "lateral_velocity")}
    deg = math.degrees(1.0)
    summary["rms"] = {
        "pitch_deg": _rms(err["theta"][sel]) * deg, "alpha_deg": _rms(err["alpha"][sel]) * deg,
        "descent_rate_mps": _rms(err["descent_rate"][sel]),
        "lateral_velocity_mps": _rms(err["lateral_velocity"][sel]),
        "altitude_m": _rms(err["altitude"][sel]), "u_mps": _rms(err["u"][sel]),
        "w_mps": _rms(err["w"][sel]), "q_dps": _rms(err["q"][sel]) * deg,
    }
    series = nees_series(res, truth, convergence_time_s=convergence_time_s, draws=draws)
    summary["nees_in_band_fraction"] = fraction_in_band(series["nees"], 4, band_probability)
    summary["nees_with_altitude_in_band_fraction"] = fraction_in_band(
        series["nees_with_altitude"], 5, band_probability)
    if "nees_given_draws" in series:
        summary["sensor_draws"] = series["draws_used"]
        summary["nees_given_sensor_draws_in_band_fraction"] = fraction_in_band(
            series["nees_given_draws"], 4, band_probability)
    b = res.baseline
    if b["t"].size:
        th = _forward_fill(b["t"], b["theta"], t)
        dr = _forward_fill(b["t"], b["descent_rate"], t)
        summary["baseline"] = {"rms": {
            "pitch_deg": _rms((th - _interp(t, truth, "theta"))[sel]) * deg,
            "descent_rate_mps": _rms((dr - _interp(t, truth, "descent_rate"))[sel]),
        }}
    return summary


def nees_series(res: OfflineResult, truth: dict[str, Array], *, convergence_time_s: float = 5.0,
                draws: Mapping[str, float | Array] | None = None) -> dict[str, Any]:
    """Per-sample NEES after the convergence time (samples with truth): ``t`` (s, bag clock),
    ``nees`` over (theta, u, w, q), ``nees_with_altitude`` over the five kinematic states, and
    with usable ``draws`` (see :func:`summarize`) ``nees_given_draws`` and ``draws_used``."""
    t = res.t
    sel = t >= t[0] + convergence_time_s if t.size else np.zeros(0, dtype=bool)
    e5 = np.stack([res.columns[n] - _interp(t, truth, n) for n in KIN], axis=1)[sel]
    ok = np.all(np.isfinite(e5), axis=1)
    c5 = res.covariance[sel][ok]
    out: dict[str, Any] = {"t": t[sel][ok], "nees": nees(e5[ok][:, 1:], c5[:, 1:, 1:]),
                           "nees_with_altitude": nees(e5[ok], c5)}
    given = _nees_given_draws(res, e5[ok][:, 1:], np.flatnonzero(sel)[ok], draws or {}, truth)
    if given is not None:
        out["nees_given_draws"], out["draws_used"] = given
    return out


def _nees_given_draws(res: OfflineResult, e4: Array, rows: NDArray[np.intp],
                      draws: Mapping[str, float | Array], truth: dict[str, Array]
                      ) -> tuple[Array, dict[str, Any]] | None:
    """NEES over (theta, u, w, q) at the estimates ``rows`` conditioned on the true values
    ``draws`` of the block's draw states (a constant, or an array at the truth stamps;
    ``consistency.conditional_on_draws``); None without usable draws or block. Also returns the
    draws used (an array as its first and last value)."""
    if rows.size == 0:
        return None
    t = res.t[rows]
    values: dict[str, Array] = {}
    for name, v in draws.items():
        if name not in res.block_names[5:]:
            continue
        arr = np.asarray(v, dtype=float)
        arr = np.full(t.shape, float(arr)) if arr.ndim == 0 else np.interp(t, truth["t"], arr)
        if np.all(np.isfinite(arr)):
            values[name] = arr
    if not values:
        return None
    k = [1, 2, 3, 4]
    m = [res.block_names.index(n) for n in values]
    b = res.block[rows]
    dc = np.stack(list(values.values()), axis=1) - res.block_mean[rows][:, m]
    try:
        e_c, c_c = conditional_on_draws(e4, b[:, k][:, :, k], b[:, k][:, :, m], b[:, m][:, :, m], dc)
    except ValueError:  # a draw block that is not positive definite: no conditional figure
        return None
    used: dict[str, Any] = {n: float(v[0]) if np.ptp(v) == 0.0 else [float(v[0]), float(v[-1])]
                            for n, v in values.items()}
    return nees(e_c, c_c), used


def compare_reference(res: OfflineResult, reference: dict[str, Array],
                      windows: dict[str, tuple[float, float]]) -> dict[str, Any]:
    """Descent rate against a logger's own estimate (``reference['descent_rate']``).

    Per window (stamps t0..t1): medians of the estimate and of the reference, the median of
    their difference and the median absolute difference.
    """
    t = res.t
    ref = np.interp(t, reference["t"], reference["descent_rate"], left=np.nan, right=np.nan)
    diff = res.columns["descent_rate"] - ref
    out: dict[str, Any] = {"median_abs_diff_mps": float(np.nanmedian(np.abs(diff)))
                           if np.any(np.isfinite(diff)) else math.nan, "windows": {}}
    for name, (t0, t1) in windows.items():
        sel = (t >= t0) & (t <= t1) & np.isfinite(diff)
        if not np.any(sel):
            out["windows"][name] = {"t0": t0, "t1": t1, "estimates": 0}
            continue
        out["windows"][name] = {
            "t0": t0, "t1": t1, "estimates": int(np.sum(sel)),
            "median_estimate_mps": float(np.median(res.columns["descent_rate"][sel])),
            "median_reference_mps": float(np.median(ref[sel])),
            "median_diff_mps": float(np.median(diff[sel])),
            "median_abs_diff_mps": float(np.median(np.abs(diff[sel]))),
        }
    return out
