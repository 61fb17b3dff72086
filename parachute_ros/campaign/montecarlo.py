"""Monte Carlo study: seeded synthetic drops (make-bag) estimated on the workers, ensemble statistics.

Per seed, one task (:func:`run_seed`): the drop bag of ``parachute-ros make-bag`` (truth with the
variable apparent-mass table when the system's own model is constant, :func:`truth_system`; the
sensor profile's error model drawn with the seed) written to a temporary directory on the worker
(or kept under ``keep_dir``), then ``estimate`` on it with the system as given
(:func:`.bag_estimate.estimate_bag`): the filter meets an imperfect model, as in the acceptance
tests. The task returns the summary and the per-sample NEES series over (theta, u, w, q) after the
convergence time, plain and given the run's recorded sensor draws (``offline.nees_series``).
:func:`report` gathers the ensemble: the average NEES against its band (:mod:`.ensemble`) and
the RMS errors with their spread over the seeds.

The defaults (:class:`DropSettings`) are the settings of the estimator documentation's Monte Carlo
figures (``benchmarks/nees_diagnosis.py --ensemble``): consumer sensors, 100 Hz IMU, 50 Hz
barometer, 25 s from 1000 m released at 10 deg, statistics from 5 s after the first estimate.
The drops are calm air: the filter runs with ``CALM_AIR`` (no vertical-wind state,
core/estimation/config.py) unless the task's ``params`` set ``model.vertical_wind``.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.campaign.bag_estimate import EstimateOptions, estimate_bag
from parachute_ros.campaign.ensemble import ensemble_nees, spread
from parachute_ros.campaign.manifest import parse_assignments
from parachute_ros.campaign.rows import error_text
from parachute_ros.core.estimation.config import CALM_AIR
from parachute_ros.core.evaluation.offline import nees_series
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.sensors.models import SensorProfile

RMS_KEYS = ("pitch_deg", "alpha_deg", "descent_rate_mps", "lateral_velocity_mps", "altitude_m", "u_mps", "w_mps",
            "q_dps")


def truth_system(source: str | Path, overrides: Sequence[str] | Mapping[str, Any] = (), *,
                 apparent_mass: str = "table", table: str = "illustrative_hemispherical") -> System:
    """The system a synthetic drop is simulated with (``make-bag --apparent-mass``): ``table``
    replaces a constant apparent-mass model by ``table``; ``as-is`` keeps the system's."""
    items = dict(overrides) if isinstance(overrides, Mapping) else parse_assignments(list(overrides), "--set")
    system = load_system(source, overrides=items)
    if apparent_mass == "table" and not system.apparent_mass.variable:
        system = load_system(source, overrides={**items, "apparent_mass": {"model": "table", "table": table}})
    return system


@dataclass(frozen=True, kw_only=True)
class DropSettings:
    duration_s: float = 25.0
    imu_rate_hz: float = 100.0
    baro_rate_hz: float = 50.0
    altitude_m: float = 1000.0  # m MSL, release
    initial_pitch_deg: float = 10.0
    convergence_time_s: float = 5.0


@dataclass(frozen=True, kw_only=True)
class SeedTask:
    seed: int
    truth: System  # simulated
    system: System  # the filter's
    profile: SensorProfile
    settings: DropSettings = field(default_factory=DropSettings)
    config: str | Path | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    keep_dir: Path | None = None  # keep the bag as keep_dir/seed_NNNN (a path the workers see)


def _estimate_seed(task: SeedTask, bag: Path) -> dict[str, Any]:
    s = task.settings
    options = DropBagOptions(duration_s=s.duration_s, altitude_m=s.altitude_m, initial_pitch_deg=s.initial_pitch_deg,
                             imu_rate_hz=s.imu_rate_hz, baro_rate_hz=s.baro_rate_hz,
                             truth_rate_hz=min(100.0, s.imu_rate_hz), seed=task.seed, force=True)
    make_drop_bag(task.truth, task.profile, bag, options)
    params = {**CALM_AIR, **task.params}  # the drops are calm air (core/estimation/config.py CALM_AIR)
    run = estimate_bag(bag, task.system, EstimateOptions(config=task.config, params=params,
                                                         convergence_time_s=s.convergence_time_s))
    assert run.truth is not None  # a synthetic bag has truth
    series = nees_series(run.result, run.truth, convergence_time_s=s.convergence_time_s, draws=run.draws)
    summary = run.summary
    return {
        "seed": task.seed, "error": "",
        "t": series["t"] - run.t0, "nees": series["nees"], "nees_given_draws": series.get("nees_given_draws"),
        "rms": {k: float(summary["rms"][k]) for k in RMS_KEYS},
        "nees_in_band": float(summary["nees_in_band_fraction"]),
        "nees_given_draws_in_band": float(summary.get("nees_given_sensor_draws_in_band_fraction", math.nan)),
        "resets": int(summary["resets"]), "descent": summary["descent"],
    }


def run_seed(task: SeedTask) -> dict[str, Any]:
    """The worker task of one seed (see the module docstring); an error is returned, not raised."""
    try:
        if task.keep_dir is not None:
            return _estimate_seed(task, task.keep_dir / f"seed_{task.seed:04d}")
        with tempfile.TemporaryDirectory(prefix="parachute_mc_") as tmp:
            return _estimate_seed(task, Path(tmp) / "bag")
    except Exception as err:  # reported in the seed's entry; the other seeds go on
        return {"seed": task.seed, "error": error_text(err)}


def report(results: Sequence[Mapping[str, Any]], *, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON report: settings, per seed figures, ensemble NEES (plain and given the draws), RMS
    spread. ``results`` in seed order."""
    ok = [r for r in results if not r["error"]]
    per_seed = []
    for r in results:
        entry: dict[str, Any] = {"seed": r["seed"], "error": r["error"]}
        if not r["error"]:
            entry.update(nees_mean=float(np.mean(r["nees"])) if len(r["nees"]) else math.nan,
                         nees_in_band=r["nees_in_band"], nees_given_draws_in_band=r["nees_given_draws_in_band"],
                         nees_given_draws_mean=float(np.mean(r["nees_given_draws"]))
                         if r["nees_given_draws"] is not None and len(r["nees_given_draws"]) else math.nan,
                         resets=r["resets"], rms=r["rms"],
                         descent_rate_median_mps=r["descent"]["descent_rate_mps"]["median"],
                         sea_level_descent_rate_median_mps=r["descent"]["sea_level_descent_rate_mps"]["median"])
        per_seed.append(entry)
    out: dict[str, Any] = {"settings": dict(settings), "runs": len(results), "failed": len(results) - len(ok),
                           "seeds": per_seed, "ensemble": {}}
    if ok:
        out["ensemble"]["nees"] = ensemble_nees([r["nees"] for r in ok]).to_dict()
        given = [r["nees_given_draws"] for r in ok if r["nees_given_draws"] is not None]
        if len(given) == len(ok):
            out["ensemble"]["nees_given_draws"] = ensemble_nees(given).to_dict()
        out["rms"] = spread([r["rms"] for r in ok])
        out["nees_in_band_per_run"] = spread([{"plain": r["nees_in_band"],
                                               "given_draws": r["nees_given_draws_in_band"]} for r in ok])
    return out


def settings_dict(*, system: str, overrides: Sequence[str], sensors: str, seeds: Sequence[int],
                  drop: DropSettings, apparent_mass: str, table: str, params: Mapping[str, Any],
                  config: str | None) -> dict[str, Any]:
    return {"system": system, "overrides": list(overrides), "sensors": sensors, "seeds": list(seeds),
            **asdict(drop), "apparent_mass": apparent_mass, "apparent_mass_table": table,
            "params": dict(params), "config": config}

