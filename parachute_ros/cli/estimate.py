"""``parachute-ros estimate``: the UKF offline on a bag; CSV, MCAP, plots, summary.

Writes into ``--out DIR``: ``estimates.csv`` (t, then value and ``_std`` of altitude, theta,
alpha, u, w, q, speed, descent_rate, lateral_velocity, SI units and rad, the bias / parameter
states, the NIS per sensor), ``baseline.csv`` (the model-free baseline), ``summary.json`` (RMS
against truth after the convergence time when the bag has ``/truth/*``, NEES and NIS band
fractions, rejected-sample and sample counts, the baseline's RMS, the comparison with a
logger's own speed estimate when the bag has ``/reference/speed``, the ``descent`` statistics:
descent rate, its equivalent sea-level rate, tilt and alpha, see
:mod:`parachute_ros.campaign.statistics`), PNG plots ``plots/*.png``
and ``estimates/`` (an MCAP bag with the input topics and the estimate topics). Times given on
the command line (``--start``, ``--end``, ``--switch-system``, ``--window``) are seconds after
the first sample of the bag.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from parachute_ros.campaign.bag_estimate import MODES, estimate_bag
from parachute_ros.core.analysis import format_table
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimator.consistency import chi2_band
from parachute_ros.core.estimator.offline import nees_series
from parachute_ros.core.system import load_system

from .common import add_system_arguments, output_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="input bag (directory, .mcap or .db3)")
    add_system_arguments(parser)
    parser.add_argument("--config", help="estimator parameters (config/estimator.yaml layout)")
    parser.add_argument("--param", action="append", default=[], metavar="name=value",
                        help="override an estimator parameter, e.g. --param baro.noise_std=25")
    parser.add_argument("--mode", default="auto",
                        choices=MODES,
                        help="sensors fused; auto: from the topics present (default)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--convergence-time", type=float, default=5.0,
                        help="RMS and NEES are taken after this many s of estimates (default 5)")
    parser.add_argument("--start", type=float, help="ignore samples before this time, s")
    parser.add_argument("--end", type=float, help="ignore samples after this time, s")
    parser.add_argument("--switch-system", action="append", default=[], metavar="T:FILE",
                        help="from time T on, a fresh filter with system FILE (canopy change)")
    parser.add_argument("--window", action="append", default=[], metavar="NAME:T0:T1",
                        help="compare with /reference/speed over T0..T1 s (repeatable)")
    parser.add_argument("--no-mcap", action="store_true", help="do not write the MCAP bag")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def parse_params(items: list[str]) -> dict[str, Any]:
    """``--param name=value`` strings -> {name: YAML value}."""
    import yaml

    updates: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--param {item!r}: expected name=value, e.g. baro.noise_std=25")
        name, value = item.split("=", 1)
        updates[name.strip()] = yaml.safe_load(value)
    return updates


def _split(text: str, n: int, what: str) -> list[str]:
    parts = text.split(":", n - 1)
    if len(parts) != n:
        raise ConfigError(f"{what} {text!r}: expected {n} ':'-separated fields")
    return parts


def _seconds(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError as err:
        raise ConfigError(f"{what}: {text!r} is not a number of seconds") from err
    if not math.isfinite(v):
        raise ConfigError(f"{what}: {text!r} is not a finite number of seconds")
    return v


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .estimate_outputs import plot_consistency, plot_estimates, write_columns, write_mcap

    bag = Path(args.bag)
    out = Path(args.out)
    targets = [out / n for n in ("estimates.csv", "baseline.csv", "summary.json")]
    extra = ([] if args.no_mcap else [out / "estimates"]) + ([] if args.no_plots else [out / "plots"])
    for p in targets + extra:  # refuse before anything is written
        output_path(p, force=args.force, what="output")
    system = load_system(args.system, overrides=list(args.overrides))
    switches = []
    for item in args.switch_system:
        t_text, path = _split(item, 2, "--switch-system")
        switches.append((_seconds(t_text, "--switch-system"), load_system(path)))
    windows = {}
    for item in args.window:
        name, a, b = _split(item, 3, "--window")
        windows[name] = (_seconds(a, "--window"), _seconds(b, "--window"))
    with ExitStack() as stack:
        def bar(total: int) -> Callable[[int], None]:  # opened once the bag is read
            update: Callable[[int], None] = stack.enter_context(
                tqdm(total=total, unit="sample", desc="estimate", leave=False)).update
            return update

        run = estimate_bag(bag, system, config=args.config, params=parse_params(args.param), mode=args.mode,
                           start_s=args.start, end_s=args.end, switches=switches, windows=windows,
                           convergence_time_s=args.convergence_time, progress=bar)
    res, summary, truth, reference, t0 = run.result, run.summary, run.truth, run.reference, run.t0
    header = [f"parachute-ros estimate {bag} --system {system.name} (mode {summary['mode']})",
              "units: SI, angles in rad; altitude of the model origin O, m MSL"]
    write_columns(targets[0], {"t": res.t - t0, **{k: v for k, v in res.columns.items()
                                                   if k != "t"}}, t0, header)
    write_columns(targets[1], {"t": res.baseline["t"] - t0, **{
        k: v for k, v in res.baseline.items() if k != "t"}}, t0, header)
    targets[2].write_text(json.dumps(summary, indent=2, default=float) + "\n")
    if not args.no_plots and res.t.size:
        plots = out / "plots"
        plots.mkdir(parents=True, exist_ok=True)
        plot_estimates(plots, res, t0, truth=truth, reference=reference, title=bag.name)
        if truth is not None:
            consistency = nees_series(res, truth, convergence_time_s=args.convergence_time, draws=run.draws)
            plot_consistency(plots, consistency, t0, title=bag.name,
                             band=chi2_band(4, run.config.health.band_probability))
    if not args.no_mcap:
        write_mcap(bag, out / "estimates", res, force=args.force)
    print(summary_table(summary))
    print(f"wrote {out}")
    return 0


def summary_table(summary: dict[str, Any]) -> str:
    rows: list[dict[str, float | str]] = []
    if "rms" in summary:
        base = summary.get("baseline", {}).get("rms", {})
        for key in ("pitch_deg", "alpha_deg", "descent_rate_mps", "lateral_velocity_mps"):
            rows.append({"RMS after convergence": key, "UKF": summary["rms"][key],
                         "baseline": base.get(key, math.nan)})
    lines = [format_table(rows)] if rows else []
    if "nees_in_band_fraction" in summary:
        lines.append(f"NEES in 95% band: {summary['nees_in_band_fraction']:.3f}")
    if "nees_given_sensor_draws_in_band_fraction" in summary:
        lines.append("NEES in 95% band given the run's sensor draws (" + ", ".join(summary["sensor_draws"])
                     + f"): {summary['nees_given_sensor_draws_in_band_fraction']:.3f}")
    nis = ", ".join(f"{k} {v:.3f}" for k, v in summary["nis_in_band_fraction"].items()
                    if math.isfinite(v))
    lines.append(f"NIS in 95% band: {nis}")
    lines.append("samples: " + ", ".join(f"{k} {v}" for k, v in summary["samples"].items()))
    lines.append("rejected: " + ", ".join(f"{k} {v}" for k, v in summary["rejected"].items()))
    lines.append(f"resets {summary['resets']}, covariance repairs {summary['repairs']}")
    d = summary.get("descent")
    if d and d["estimates"]:
        lines.append(f"descent rate after convergence: median {d['descent_rate_mps']['median']:.3f} m/s, "
                     f"equivalent sea-level {d['sea_level_descent_rate_mps']['median']:.3f} m/s "
                     f"(mean altitude {d['altitude_mean_m']:.0f} m); tilt RMS {d['tilt_deg']['rms']:.2f} deg, "
                     f"alpha mean {d['alpha_deg']['mean']:.2f} deg")
    for name, w in summary.get("reference", {}).get("windows", {}).items():
        if w.get("estimates"):
            lines.append(f"{name}: descent rate median {w['median_estimate_mps']:.3f} m/s vs "
                         f"logger {w['median_reference_mps']:.3f} m/s (median diff "
                         f"{w['median_diff_mps']:+.3f}, median |diff| "
                         f"{w['median_abs_diff_mps']:.3f})")
    return "\n".join(lines)
