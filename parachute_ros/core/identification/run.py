"""identify(): the whole identification of one canopy from one or more sample series.

Steps: checks (an IMU is needed for the parameters seen through the pitch oscillation), the IMU
decimated (:func:`.likelihood.decimate`), start values from the filter's learned states
(:func:`.fit.learned_start`), the prediction-error fit with its Fisher information
(:func:`.fit.fit`), the identified system, criterion slices through tau and k33, the pitch
history re-simulated with the identified and with the nominal constants, and optionally tau per
segment (:mod:`.segments`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError, SolverError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.identification.descent import descent_check
from parachute_ros.core.identification.fit import FitResult, fit, learned_start
from parachute_ros.core.identification.likelihood import (
    Criterion,
    Evaluation,
    baro_block_std,
    baro_factor,
    decimate,
    identification_config,
)
from parachute_ros.core.identification.parameters import DEFAULT_PARAMETERS, PARAMETERS, nominal_values, system_with
from parachute_ros.core.identification.pool import Workers, locked
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

Array = NDArray[np.float64]
Progress = Callable[[str], None]


@dataclass
class Identification:
    names: tuple[str, ...]
    nominal: dict[str, float]
    fit: FitResult
    system: System  # identified (unidentifiable parameters at their start values)
    values: dict[str, float]  # every parameter of the identified system
    slices: dict[str, list[tuple[float, float]]]  # parameter -> (value, J) with the others fixed
    pitch: dict[str, Array]  # t (s from the first estimate), measured, identified, nominal
    decimation: int
    extra: dict[str, Any] = field(default_factory=dict)


def check_series(series: Sequence[SampleSeries], names: Sequence[str]) -> None:
    for i, s in enumerate(series):
        if not len(s):
            raise ConfigError(f"bag {i + 1}: no /imu/data or /baro samples in the selected window")
        has_imu = bool(np.any(s.kind == IMU))
        if not has_imu:
            need = [n for n in names if PARAMETERS[n].needs_oscillation or n == "k33"]
            if need:
                raise ConfigError(f"bag {i + 1}: no IMU samples, but {', '.join(need)} can only be "
                                  "identified from the pitch motion the IMU measures; use --params ct0")
        if not np.any(s.kind == BAROMETER) and "ct0" in names:
            raise ConfigError(f"bag {i + 1}: no barometer samples, but ct0 (the drag) is identified "
                              "from the descent rate the barometer measures")


def identify(series: Sequence[SampleSeries], system: System, cfg: EstimatorConfig, *,
             names: Sequence[str] = DEFAULT_PARAMETERS, decimation: int = 16,
             slice_points: int = 5, progress: Progress | None = None,
             truth_pitch: tuple[Array, Array] | None = None, workers: int | None = None) -> Identification:
    """The identification of the module docstring. ``workers``: threads that run the
    independent filter runs (Jacobian columns, profile and slice points) concurrently (None:
    :func:`.pool.default_workers`; 1: serial); the result does not depend on it."""
    names = tuple(names)
    check_series(series, names)
    with Workers(workers) as pool:
        return _identify(series, system, cfg, names=names, decimation=decimation, slice_points=slice_points,
                         progress=locked(progress), truth_pitch=truth_pitch, pool=pool)


def _identify(series: Sequence[SampleSeries], system: System, cfg: EstimatorConfig, *,
              names: tuple[str, ...], decimation: int, slice_points: int, progress: Progress | None,
              truth_pitch: tuple[Array, Array] | None, pool: Workers) -> Identification:
    dec = [decimate(s, decimation) for s in series]
    start = learned_start(system, cfg, dec)
    if progress:
        progress("start values")
    kb = baro_factor(series[0], decimation)
    white = identification_config(cfg, decimation=decimation, baro=kb).baro.noise_std
    block = max(baro_block_std(s, kb, white) for s in series) if kb > 1 else 0.0
    crit = Criterion(system, identification_config(cfg, decimation=decimation, baro=kb, baro_block=block), dec,
                     names)
    result = fit(crit, start, progress=progress, workers=pool)
    values = dict(start)
    for n in names:
        if result.fisher.identifiable[n]:
            values[n] = result.values[n]
    identified = system_with(system, values)
    points: list[tuple[str, float]] = []  # (parameter, value) of the slices
    for n in ("tau", "k33"):
        if n not in names or slice_points < 2:
            continue
        v = result.values[n]
        sd = result.fisher.std[n]
        half = 3.0 * sd if math.isfinite(sd) and sd > 0 else 0.2 * max(abs(v), 0.1)
        half = max(half, 0.02 if n == "tau" else 0.01 * v)
        for x in np.linspace(v - half, v + half, slice_points):
            lo = PARAMETERS[n].lower
            points.append((n, max(float(x), lo if not PARAMETERS[n].log else lo * 1.001)))

    def point(job: tuple[str, float] | None) -> tuple[float, list[Evaluation]]:
        if job is None:  # the identified system
            _, _, evs = crit.residuals(values)
            return math.nan, evs
        e, _, _ = crit.residuals({**start, **result.values, job[0]: job[1]})
        if progress:
            progress(f"slice {job[0]}")
        return 0.5 * float(e @ e), []

    done = pool.map(point, [*points, None])
    slices: dict[str, list[tuple[float, float]]] = {}
    for (n, x), (cost, _) in zip(points, done[:-1], strict=True):
        slices.setdefault(n, []).append((x, cost))
    evs = done[-1][1]
    pitch: dict[str, Array] = {}  # no pitch is measured without the IMU
    if crit.counts().get("gyro", 0):
        pitch = resimulate(evs[0].result.columns, system, identified, skip_s=crit.skip_s, truth=truth_pitch)
    cols = evs[0].result.columns
    extra: dict[str, Any] = {
        "mean_altitude_m": float(np.mean(cols["altitude"])) if cols["t"].size else 1000.0,
        "nis": {k: (cols["t"] - cols["t"][0], v) for k, v in evs[0].nis.items()},
        "skip_s": crit.skip_s, "criterion": crit,
        "descent": descent_check(series, system, identified, skip_s=crit.skip_s)}
    return Identification(names, nominal_values(system), result, identified, values, slices, pitch,
                          decimation, extra)


def resimulate(cols: dict[str, Array], nominal: System, identified: System, *, skip_s: float,
               truth: tuple[Array, Array] | None = None) -> dict[str, Array]:
    """Pitch history re-simulated from the filter's state ``skip_s`` after its first estimate
    with the identified and with the nominal system, next to the measured pitch (the bag's
    truth when given — stamps in the same clock as ``cols['t']`` —, else the filter's estimate)."""
    t = cols["t"]
    if t.size == 0:
        return {}
    i0 = int(np.searchsorted(t, t[0] + skip_s))
    i0 = min(i0, t.size - 1)
    y0 = (0.0, float(cols["altitude"][i0]), float(cols["theta"][i0]), float(cols["u"][i0]),
          float(cols["w"][i0]), float(cols["q"][i0]))
    dur = float(t[-1] - t[i0])
    out: dict[str, Array] = {}
    grid = t[i0] + np.arange(0.0, dur, 0.02)
    out["t"] = grid - t[0]
    if truth is not None:
        out["measured"] = np.interp(grid, truth[0], truth[1])
        out["measured_source"] = np.array([1.0])
    else:
        out["measured"] = np.interp(grid, t, cols["theta"])
        out["measured_source"] = np.array([0.0])
    for key, sys_k in (("identified", identified), ("nominal", nominal)):
        if dur <= 0.05:
            out[key] = np.full(grid.size, math.nan)
            continue
        opts = SimulationOptions(duration_s=dur, initial_state=y0, output_dt_s=0.02,
                                 ground_altitude_m=None)
        try:
            sim = simulate(sys_k, opts)
        except SolverError:  # a start state far from the model's motion (the filter misfit the data):
            out[key] = np.full(grid.size, math.nan)  # no re-simulated pitch, the fit itself stands
            continue
        out[key] = np.interp(grid - t[i0], sim.t, sim["theta"])
    return out


def pitch_rms(pitch: dict[str, Array], key: str) -> float:
    d = pitch[key] - pitch["measured"]
    d = d[np.isfinite(d)]
    return float(np.sqrt(np.mean(d * d))) if d.size else math.nan
