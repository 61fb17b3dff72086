"""Estimate one bag: the offline UKF and the summary that ``parachute-ros estimate`` writes.

:func:`estimate_bag` is the whole computation of ``estimate`` (the command adds the real-log
preparation as :attr:`EstimateOptions.prepare`, then the files and plots); ``campaign`` and
``montecarlo`` call it on their workers. Times (``start_s``, ``end_s``, the switch times, the
windows) are seconds after ``t0``: the first sample of the bag, or with ``log_clock`` time 0 of
the log's own clock (``log_epoch_s``). The summary is ``offline.summarize``'s, plus ``descent``
(:func:`.statistics.descent_statistics`), ``bag``, ``system``, ``mode``, ``t0`` (s, a stamp) and,
for a bag with ``/reference/speed``, ``reference`` (``offline.compare_reference``).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.errors import BagError
from parachute_ros.bag.reader import bag_custom_data, log_epoch_s, read_reference, read_series, read_truth
from parachute_ros.campaign.statistics import descent_statistics
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import EstimatorConfig, load_estimator_config
from parachute_ros.core.evaluation.draws import conditioning_draws
from parachute_ros.core.evaluation.offline import OfflineResult, compare_reference, run_offline, summarize
from parachute_ros.core.evaluation.phased import run_phases
from parachute_ros.core.evaluation.phases import Flight, Phase
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

Array = NDArray[np.float64]
MODES = ("auto", "imu_baro", "baro_only", "imu_only")


class Prepared(NamedTuple):
    """The series, configuration and systems (the bag's, then the phase systems) after a
    preparation step, the flight phases to estimate one by one (None: the whole series with the
    switches), what was applied (``summary.json``'s ``sensors``) and the sensors whose noise each
    steady phase matches (``run_phases``)."""

    series: SampleSeries
    config: EstimatorConfig
    systems: list[System]
    flight: Flight | None
    info: dict[str, Any]
    adaptive_sensors: tuple[str, ...] = ()


#: (series, configuration, [system, *phase systems], t0 s) -> :class:`Prepared`
Prepare = Callable[[SampleSeries, EstimatorConfig, list[System], float], Prepared]


@dataclass(frozen=True)
class EstimateOptions:
    """How a bag is estimated. ``config``: a YAML path or mapping (``load_estimator_config``);
    ``params``: parameter overrides by name; ``mode``: ``auto`` or a mode; ``start_s``, ``end_s``:
    the window kept; ``switches``: (time, system) of fresh filters; ``windows``: name -> (t0, t1)
    compared with ``/reference/speed``; all times s after ``t0`` (module docstring).
    ``phase_systems``: flight phase name -> its system; ``prepare``: the real-log step of
    ``estimate`` (sensors, flight phases: ``cli/estimate_real.py``), run after the window and the
    configuration."""

    config: str | Path | Mapping[str, Any] | None = None
    params: Mapping[str, Any] | None = None
    mode: str = "auto"
    start_s: float | None = None
    end_s: float | None = None
    switches: Sequence[tuple[float, System]] = ()
    windows: Mapping[str, tuple[float, float]] | None = None
    convergence_time_s: float = 5.0
    log_clock: bool = False
    phase_systems: Mapping[str, System] = field(default_factory=dict)
    prepare: Prepare | None = None


@dataclass
class BagEstimate:
    bag: Path
    system: System
    config: EstimatorConfig
    t0: float  # s, the stamp times are counted from (EstimateOptions.log_clock)
    result: OfflineResult
    summary: dict[str, Any]
    truth: dict[str, Array] | None
    reference: dict[str, Array] | None
    draws: dict[str, float | Array] | None  # the recorded sensor draws conditioned on, if any
    series: SampleSeries  # the samples estimated (window, preparation applied)
    flight: Flight | None = None  # the phases estimated one by one, if any
    parts: list[tuple[Phase, System, OfflineResult]] = field(default_factory=list)  # by phase
    sensors: dict[str, Any] = field(default_factory=dict)  # Prepared.info


def estimator_config(series: SampleSeries, *, config: str | Path | Mapping[str, Any] | None = None,
                     params: Mapping[str, Any] | None = None, mode: str = "auto") -> EstimatorConfig:
    """The estimator parameters: ``config`` (a YAML path or mapping, see ``load_estimator_config``;
    None: the defaults), then ``params`` (name -> value), then ``mode`` (``auto``: from the
    sensors present in ``series``) unless ``params`` sets it."""
    if mode not in MODES:
        raise ConfigError(f"mode: must be one of {list(MODES)}, got {mode!r}")
    cfg = load_estimator_config(config)
    updates = dict(params or {})
    if mode == "auto":
        has_imu = bool(np.any(series.kind == IMU))
        has_baro = bool(np.any(series.kind == BAROMETER))
        mode = "imu_baro" if has_imu and has_baro else "imu_only" if has_imu else "baro_only"
    updates.setdefault("mode", mode)
    return cfg.with_updates(updates)


def sensor_draws(bag: Path, system: System, truth: dict[str, Array]) -> dict[str, float | Array] | None:
    """The sensor model's draws a synthetic bag records, as filter state values to condition on
    (``draws.conditioning_draws``); None if the bag has none; a malformed record is reported and
    not used."""
    try:
        text = bag_custom_data(bag).get("parachute_ros.sensor_draws")
        return None if text is None else conditioning_draws(json.loads(text), system, truth)
    except (BagError, ValueError) as err:  # json.JSONDecodeError is a ValueError
        print(f"warning: bag {str(bag)!r}: sensor draws not used: {err}", file=sys.stderr)
        return None


def estimate_bag(bag: str | Path, system: System, options: EstimateOptions = EstimateOptions(), *,
                 progress: Callable[[int], Callable[[int], None]] | None = None) -> BagEstimate:
    """Run the offline estimator on ``bag`` (see the module docstring); raises
    :class:`BagError` / :class:`ConfigError` naming the bag on bad input. ``progress``: called
    once the bag is read with the number of samples to run; returns the callback the filter
    calls with the number of samples done since its last call."""
    o = options
    path = Path(bag)
    series = read_series(path, missing="skip")
    if not len(series):
        raise ConfigError(f"bag {str(path)!r}: no /imu/data or /baro samples")
    stamps = series.t
    t0 = log_epoch_s(path) if o.log_clock else float(stamps[0])
    lo = -math.inf if o.start_s is None else t0 + o.start_s
    hi = math.inf if o.end_s is None else t0 + o.end_s
    series = series.select((stamps >= lo) & (stamps <= hi))
    if not len(series):
        clock = "log clock" if o.log_clock else "after the first sample"
        raise ConfigError(f"start/end: no sample of {str(path)!r} in [{lo - t0:g}, {hi - t0:g}] s ({clock}); "
                          f"the log runs {stamps[0] - t0:g} .. {stamps[-1] - t0:g} s")
    cfg = estimator_config(series, config=o.config, params=o.params, mode=o.mode)
    systems = [system, *o.phase_systems.values()]
    prepared = Prepared(series, cfg, systems, None, {}) if o.prepare is None else o.prepare(series, cfg, systems, t0)
    series, cfg, systems, flight, info, adaptive = prepared
    system, phase_systems = systems[0], dict(zip(o.phase_systems, systems[1:], strict=True))
    update = progress(len(series)) if progress is not None else None
    parts: list[tuple[Phase, System, OfflineResult]] = []
    if flight is not None:
        res, parts = run_phases(series, flight, system, phase_systems, cfg, progress=update,
                                adaptive_sensors=adaptive)
    else:
        res = run_offline(series, system, cfg, switches=[(t0 + t, s) for t, s in o.switches], progress=update)
    truth = read_truth(path)
    reference = read_reference(path)
    draws = sensor_draws(path, system, truth) if truth is not None else None
    summary = summarize(res, truth, convergence_time_s=o.convergence_time_s,
                        band_probability=cfg.health.band_probability, draws=draws)
    summary["descent"] = descent_statistics(res, convergence_time_s=o.convergence_time_s,
                                            attitude=cfg.mode != "baro_only")
    summary.update(bag=str(path), system=system.name, mode=cfg.mode, t0=t0)
    if reference is not None:
        spans = {k: (t0 + a, t0 + b) for k, (a, b) in (o.windows or {}).items()}
        summary["reference"] = compare_reference(res, reference, spans)
    return BagEstimate(path, system, cfg, t0, res, summary, truth, reference, draws, series, flight, parts, info)
