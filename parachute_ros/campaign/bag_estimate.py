"""Estimate one bag: the offline UKF and the summary that ``parachute-ros estimate`` writes.

:func:`estimate_bag` is the whole computation of ``estimate`` (the command adds the files and
plots); ``campaign`` and ``montecarlo`` call it on their workers. Times (``start_s``, ``end_s``,
the switch times, the windows) are seconds after the first sample of the bag. The summary is
``offline.summarize``'s, plus ``bag``, ``system``, ``mode``, ``t0`` (s, stamp of the first
sample), ``descent`` (:func:`.statistics.descent_statistics`) and, for a bag with
``/reference/speed``, ``reference`` (``offline.compare_reference``).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.errors import BagError
from parachute_ros.bag.reader import bag_custom_data, read_reference, read_series, read_truth
from parachute_ros.campaign.statistics import descent_statistics
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import EstimatorConfig, load_estimator_config
from parachute_ros.core.evaluation.draws import conditioning_draws
from parachute_ros.core.evaluation.offline import OfflineResult, compare_reference, run_offline, summarize
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

Array = NDArray[np.float64]
MODES = ("auto", "imu_baro", "baro_only", "imu_only")


@dataclass
class BagEstimate:
    bag: Path
    system: System
    config: EstimatorConfig
    t0: float  # s, stamp of the bag's first IMU or barometer sample
    result: OfflineResult
    summary: dict[str, Any]
    truth: dict[str, Array] | None
    reference: dict[str, Array] | None
    draws: dict[str, float | Array] | None  # the recorded sensor draws conditioned on, if any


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


def estimate_bag(bag: str | Path, system: System, *, config: str | Path | Mapping[str, Any] | None = None,
                 params: Mapping[str, Any] | None = None, mode: str = "auto",
                 start_s: float | None = None, end_s: float | None = None,
                 switches: Sequence[tuple[float, System]] = (),
                 windows: Mapping[str, tuple[float, float]] | None = None,
                 convergence_time_s: float = 5.0,
                 progress: Callable[[int], Callable[[int], None]] | None = None) -> BagEstimate:
    """Run the offline estimator on ``bag`` (see the module docstring); raises
    :class:`BagError` / :class:`ConfigError` naming the bag on bad input. ``progress``: called
    once the bag is read with the number of samples to run; returns the callback the filter
    calls with the number of samples done since its last call."""
    path = Path(bag)
    series = read_series(path, missing="skip")
    if not len(series):
        raise ConfigError(f"bag {str(path)!r}: no /imu/data or /baro samples")
    stamps = series.t
    t0 = float(stamps[0])
    lo = -math.inf if start_s is None else t0 + start_s
    hi = math.inf if end_s is None else t0 + end_s
    series = series.select((stamps >= lo) & (stamps <= hi))
    if not len(series):
        raise ConfigError(f"bag {str(path)!r}: no samples between {start_s} and {end_s} s")
    cfg = estimator_config(series, config=config, params=params, mode=mode)
    update = progress(len(series)) if progress is not None else None
    res = run_offline(series, system, cfg, switches=[(t0 + t, s) for t, s in switches], progress=update)
    truth = read_truth(path)
    reference = read_reference(path)
    draws = sensor_draws(path, system, truth) if truth is not None else None
    summary = summarize(res, truth, convergence_time_s=convergence_time_s,
                        band_probability=cfg.health.band_probability, draws=draws)
    summary.update(bag=str(path), system=system.name, mode=cfg.mode, t0=t0)
    summary["descent"] = descent_statistics(res, convergence_time_s=convergence_time_s,
                                            attitude=cfg.mode != "baro_only")
    if reference is not None:
        spans = {k: (t0 + a, t0 + b) for k, (a, b) in (windows or {}).items()}
        summary["reference"] = compare_reference(res, reference, spans)
    return BagEstimate(path, system, cfg, t0, res, summary, truth, reference, draws)
