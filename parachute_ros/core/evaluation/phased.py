"""The offline filter phase by phase: a fresh filter per steady phase, each with its system.

:func:`run_phases` runs :func:`.offline.run_offline` on the samples of every steady window of a
:class:`~parachute_ros.core.evaluation.phases.Flight` (inflation transients, deployment shocks, the ascent,
still and far segments left out), re-initialised at the start of each, and joins the results
into one :class:`~.offline.OfflineResult` for the outputs. :func:`phase_metrics` compares a
phase's descent rate with the barometric-derivative reference (3 s,
:func:`~parachute_ros.core.evaluation.phases.reference_descent_rate`) and, when the bag has one, with the
logger's own speed.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.health import DIMENSIONS
from parachute_ros.core.evaluation.adaptive import adapted_config
from parachute_ros.core.evaluation.consistency import fraction_in_band
from parachute_ros.core.evaluation.offline import OfflineResult, merge_health, run_offline
from parachute_ros.core.evaluation.phases import Flight, Phase, reference_descent_rate, running_median
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import SampleSeries

Array = NDArray[np.float64]


def run_phases(series: SampleSeries, flight: Flight, default: System, systems: Mapping[str, System],
               cfg: EstimatorConfig, *, progress: Callable[[int], None] | None = None,
               adaptive_sensors: tuple[str, ...] = (), iterations: int = 2,
               ) -> tuple[OfflineResult, list[tuple[Phase, System, OfflineResult]]]:
    """(joined result, [(phase, system, result)]) over the steady phases (stamps of ``series``).
    ``adaptive_sensors``: their noise matched to the phase's innovations (:mod:`.adaptive`),
    the scales in each result's ``health['adaptive_noise_variance_scale']``."""
    t = series.t
    parts: list[tuple[Phase, System, OfflineResult]] = []
    for phase in flight.steady():
        assert phase.steady is not None
        a, b = phase.steady
        system = systems.get(phase.name, default)
        part = series.select((t >= a) & (t <= b))
        if not len(part):
            continue
        res = run_offline(part, system, cfg, progress=progress)
        if adaptive_sensors:
            cfg_k, scales = cfg, dict[str, float]()
            for _ in range(iterations):
                cfg_k, scales = adapted_config(cfg_k, cfg, res, adaptive_sensors)
                res = run_offline(part, system, cfg_k)
            res.health["adaptive_noise_variance_scale"] = scales
        parts.append((phase, system, res))
    if not parts:
        raise ValueError("no samples in any steady phase")
    return join([r for _, _, r in parts]), parts


def join(results: list[OfflineResult]) -> OfflineResult:
    """Results of consecutive runs as one (columns, blocks and baselines concatenated, counts
    added); every run has the same state layout."""
    first = results[0]
    cols = {k: np.concatenate([r.columns[k] for r in results]) for k in first.columns}
    base = {k: np.concatenate([r.baseline[k] for r in results]) for k in first.baseline}
    health = first.health
    for r in results[1:]:
        health = merge_health(health, r.health)
    samples = dict(sum((Counter(r.samples) for r in results), Counter()))
    return OfflineResult(cols, np.concatenate([r.block for r in results]), first.block_names,
                         np.concatenate([r.block_mean for r in results]), base, health,
                         {k: int(samples.get(k, 0)) for k in first.samples})


def ten_second_means(t: Array, diff: Array, std: Array, block_s: float) -> tuple[int, float]:
    """(blocks, fraction whose mean difference lies within 2 x their mean std)."""
    if t.size == 0:
        return 0, math.nan
    k = np.floor((t - t[0]) / block_s).astype(int)
    inside = []
    for j in range(int(k.max()) + 1):
        sel = (k == j) & np.isfinite(diff)
        if np.count_nonzero(sel) >= 5 and t[sel][-1] - t[sel][0] >= 0.8 * block_s:
            inside.append(abs(float(np.mean(diff[sel]))) <= 2.0 * float(np.mean(std[sel])))
    return len(inside), (float(np.mean(inside)) if inside else math.nan)


def descent_reference(t: Array, pressure: Array) -> Array:
    """The 3 s barometric-derivative reference of the descent rate (m/s, down +) at the
    barometer stamps ``t`` (s) from the pressures (Pa): ISA altitude, spikes removed by a 0.5 s
    running median, :func:`~parachute_ros.core.evaluation.phases.reference_descent_rate`."""
    if not t.size:
        return np.zeros(0)
    h = atmosphere.altitude_from_pressure(np.clip(pressure, 1000.0, 113000.0))
    return reference_descent_rate(t, running_median(t, h, 0.5))


#: spin about the symmetry axis (deg/s, median over a steady phase) above which the pitch-plane
#: filter's IMU model does not hold: the planar model's body axes do not roll, so a store that
#: rolls 90 deg within 3 s (about one pitch period of the presets, 2-3 s) moves its pitch plane
#: out of the gyro's y axis within an oscillation (the real FIRM sections roll 100-600 deg/s,
#: issue 17); the 3-D filter (``estimate3d``) models the spin
PLANAR_SPIN_LIMIT_DPS = 30.0


def imu_rates(series: SampleSeries, system: System, t0: float, t1: float) -> dict[str, float]:
    """Median rate magnitude |omega| and median |spin| (the rate about the store's symmetry axis,
    body z of ``system``'s IMU mounting), deg/s, of the gyro samples stamped in [t0, t1] s; NaN
    without samples."""
    imu = series.imu
    sel = (imu.t >= t0) & (imu.t <= t1)
    if not np.any(sel):
        return {"rate_median_dps": math.nan, "spin_rate_median_dps": math.nan}
    g = np.asarray(imu.gyro, dtype=float)[sel]
    axis = sensor_from_body(system)[:, 2]  # body z in sensor axes (v_sensor = R v_B)
    return {"rate_median_dps": float(np.degrees(np.median(np.linalg.norm(g, axis=1)))),
            "spin_rate_median_dps": float(np.degrees(np.median(np.abs(g @ axis))))}


def phase_metrics(phase: Phase, system: System, res: OfflineResult, ref_t: Array, ref_v: Array, *,
                  sensors: tuple[str, ...], band_probability: float, epoch_s: float = 0.0,
                  logger: dict[str, Array] | None = None, block_s: float = 10.0) -> dict[str, Any]:
    """Figures of one steady phase (times in the log's clock: stamps minus ``epoch_s``)."""
    t = res.t
    v, s = res.columns["descent_rate"], res.columns["descent_rate_std"]
    ref = np.interp(t, ref_t, ref_v, left=np.nan, right=np.nan)
    diff = v - ref
    ok = np.isfinite(diff)
    assert phase.steady is not None
    blocks, inside = ten_second_means(t, diff, s, block_s)
    out: dict[str, Any] = {
        "steady_s": [phase.steady[0] - epoch_s, phase.steady[1] - epoch_s], "system": system.name,
        "estimates": int(t.size), "resets": res.health["resets"], "reset_reasons": res.health["reset_reasons"],
        "nis_in_band_fraction": {n: fraction_in_band(res.columns[f"nis_{n}"], DIMENSIONS[n], band_probability)
                                 for n in sensors},
        "rejected": {n: res.health["sensors"][n]["rejected"] for n in sensors},
        "adaptive_noise_variance_scale": res.health.get("adaptive_noise_variance_scale"),
        "descent_rate_median_mps": float(np.median(v)) if t.size else math.nan,
        "descent_rate_std_median_mps": float(np.median(s)) if t.size else math.nan,
        "reference_median_mps": float(np.nanmedian(ref)) if np.any(ok) else math.nan,
        "median_error_mps": float(np.median(diff[ok])) if np.any(ok) else math.nan,
        "median_abs_error_mps": float(np.median(np.abs(diff[ok]))) if np.any(ok) else math.nan,
        "ten_s_blocks": blocks, "ten_s_means_within_2sigma_fraction": inside,
    }
    if "wind_up" in res.columns and t.size:  # the vertical wind state (model.vertical_wind)
        out["wind_up_median_mps"] = float(np.median(res.columns["wind_up"]))
        out["wind_up_std_median_mps"] = float(np.median(res.columns["wind_up_std"]))
    if logger is not None and t.size:
        lv = np.interp(t, logger["t"], logger["descent_rate"], left=np.nan, right=np.nan)
        d = v - lv
        if np.any(np.isfinite(d)):
            out["logger_median_mps"] = float(np.nanmedian(lv))
            out["logger_median_diff_mps"] = float(np.nanmedian(d))
    return out
