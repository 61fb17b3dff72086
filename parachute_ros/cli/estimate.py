"""``parachute-ros estimate``: the UKF offline on a bag; CSV, MCAP, plots, summary.

Writes into ``--out DIR``: ``estimates.csv`` (t, then value and ``_std`` of altitude, theta,
alpha, u, w, q, speed, descent_rate, lateral_velocity, SI units and rad, the bias / parameter
states, with the vertical-wind state ``wind_up`` also ``air_descent_rate`` (the sink relative to
the air; ``descent_rate`` is the inertial one), the NIS per sensor), ``baseline.csv`` (the
model-free baseline), ``summary.json`` (RMS against truth after the convergence time when the
bag has ``/truth/*``, NEES and NIS band fractions, rejected-sample and sample counts, the
baseline's RMS, the comparison with a logger's own speed estimate when the bag has
``/reference/speed``), PNG plots ``plots/*.png`` and ``estimates/`` (an MCAP bag with the input
topics and the estimate topics). Times given on the command line (``--start``, ``--end``,
``--switch-system``, ``--window``) are seconds after the log's own clock: the bag's stamps minus
its ``parachute_ros.epoch_ns`` (the time column of an imported CSV, AltOS time, the simulation
time of a make-bag bag), the ``t`` of the CSVs too.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from parachute_ros.campaign.bag_estimate import EstimateOptions, Prepared, estimate_bag
from parachute_ros.cli.common import add_system_arguments, output_path
from parachute_ros.cli.estimate_real import apply_sensors
from parachute_ros.cli.flight import detect_flight
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.evaluation.offline import nees_series
from parachute_ros.core.evaluation.phased import PLANAR_SPIN_LIMIT_DPS, descent_reference, imu_rates, phase_metrics
from parachute_ros.core.evaluation.phases import Flight
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.model.system_phases import load_phase_systems
from parachute_ros.core.sensors.series import SampleSeries
from parachute_ros.core.simulation.analysis import format_table
from parachute_ros.core.simulation.io import strict_dumps


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="input bag (directory, .mcap or .db3)")
    add_system_arguments(parser)
    parser.add_argument("--config", help="estimator parameters (config/estimator.yaml layout)")
    parser.add_argument("--param", action="append", default=[], metavar="name=value",
                        help="override an estimator parameter, e.g. --param baro.noise_std=25")
    parser.add_argument("--mode", default="auto",
                        choices=("auto", "imu_baro", "baro_only", "imu_only"),
                        help="sensors fused; auto: from the topics present (default)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--convergence-time", type=float, default=5.0,
                        help="RMS and NEES are taken after this many s of estimates (default 5)")
    parser.add_argument("--start", type=float, help="ignore samples before this time (log clock), s")
    parser.add_argument("--end", type=float, help="ignore samples after this time (log clock), s")
    parser.add_argument("--switch-system", action="append", default=[], metavar="T:FILE",
                        help="from time T on, a fresh filter with system FILE (canopy change)")
    parser.add_argument("--window", action="append", default=[], metavar="NAME:T0:T1",
                        help="compare with /reference/speed over T0..T1 s (repeatable)")
    parser.add_argument("--sensors", help="sensor profile (e.g. written by parachute-ros calibrate): noise, "
                        "ranges, and its calibration section's IMU mounting and gyro bias")
    parser.add_argument("--no-calibrate", action="store_true",
                        help="do not calibrate the sensors from the log itself (without --sensors)")
    parser.add_argument("--phases", choices=("auto", "off"), default="auto",
                        help="auto: estimate each steady flight phase the log shows (apogee, main "
                             "deployment, landing) with a fresh filter and the phase's system; off: "
                             "the whole log (also when --start, --end or --switch-system is given)")
    parser.add_argument("--adaptive-noise", choices=("off", "phase"), default="phase",
                        help="phase (default): match each fused sensor's noise to the innovations of every "
                             "steady phase (bounded covariance matching, core/evaluation/adaptive.py; chosen "
                             "by measurement on the real logs of bags/); off: the noise as configured")
    parser.add_argument("--no-mcap", action="store_true", help="do not write the MCAP bag")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def _parse_value(text: str) -> Any:
    import yaml

    return yaml.safe_load(text)


def _params(args: argparse.Namespace) -> dict[str, Any]:
    """The estimator parameters of ``--param`` (name -> value)."""
    updates: dict[str, Any] = {}
    for item in args.param:
        if "=" not in item:
            raise ConfigError(f"--param {item!r}: expected name=value, e.g. baro.noise_std=25")
        name, value = item.split("=", 1)
        updates[name.strip()] = _parse_value(value)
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

    from parachute_ros.cli.estimate_outputs import plot_consistency, plot_estimates, write_columns, write_mcap

    bag = Path(args.bag)
    out = Path(args.out)
    targets = [out / n for n in ("estimates.csv", "baseline.csv", "summary.json")]
    extra = ([] if args.no_mcap else [out / "estimates"]) + ([] if args.no_plots else [out / "plots"])
    for p in targets + extra:  # refuse before anything is written
        output_path(p, force=args.force, what="output")
    system, phase_systems = load_phase_systems(args.system, overrides=list(args.overrides))
    switches = []
    for item in args.switch_system:
        t_text, path = _split(item, 2, "--switch-system")
        switches.append((_seconds(t_text, "--switch-system"), load_system(path)))
    windows = {}
    for item in args.window:
        name, a, b = _split(item, 3, "--window")
        windows[name] = (_seconds(a, "--window"), _seconds(b, "--window"))
    manual = args.start is not None or args.end is not None or bool(args.switch_system)

    def prepare(series: SampleSeries, cfg: EstimatorConfig, systems: list[System], t0: float) -> Prepared:
        """The real-log step (cli/estimate_real.py): the flight phases, the sensors applied."""
        flight = detect_flight(bag, series) if args.phases == "auto" and not manual else None
        series, cfg, systems, info = apply_sensors(args, series, cfg, systems, flight, t0)
        adaptive = FUSED[cfg.mode][:3] if args.adaptive_noise == "phase" else ()
        return Prepared(series, cfg, systems, flight, info, adaptive)

    bars: list[Any] = []

    def progress(total: int) -> Any:
        bars.append(tqdm(total=total, unit="sample", desc="estimate", leave=False))
        return bars[-1].update

    options = EstimateOptions(
        config=args.config, params=_params(args), mode=args.mode, start_s=args.start, end_s=args.end,
        switches=switches, windows=windows, convergence_time_s=args.convergence_time, log_clock=True,
        phase_systems=phase_systems, prepare=prepare)
    try:
        done = estimate_bag(bag, system, options, progress=progress)
    finally:
        for bar in bars:
            bar.close()
    res, cfg, t0, system, truth, reference = done.result, done.config, done.t0, done.system, done.truth, done.reference
    summary = only_fused(done.summary, cfg.mode)
    summary["sensors"] = done.sensors
    if done.flight is not None:
        summary["flight"] = flight_summary(done.flight, t0)
        summary["phases"] = phases_summary(done.series, done.parts, cfg, reference, t0)
    header = [f"parachute-ros estimate {bag} --system {system.name} (mode {cfg.mode})",
              "units: SI, angles in rad; altitude of the model origin O, m MSL"]
    write_columns(targets[0], {"t": res.t - t0, **{k: v for k, v in res.columns.items()
                                                   if k != "t"}}, t0, header)
    write_columns(targets[1], {"t": res.baseline["t"] - t0, **{
        k: v for k, v in res.baseline.items() if k != "t"}}, t0, header)
    targets[2].write_text(strict_dumps(summary, indent=2) + "\n")
    if not args.no_plots and res.t.size:
        plots = out / "plots"
        plots.mkdir(parents=True, exist_ok=True)
        plot_estimates(plots, res, t0, truth=truth, reference=reference, title=bag.name)
        if truth is not None:
            consistency = nees_series(res, truth, convergence_time_s=args.convergence_time, draws=done.draws)
            plot_consistency(plots, consistency, t0, title=bag.name,
                             band=chi2_band(4, cfg.health.band_probability))
    if not args.no_mcap:
        write_mcap(bag, out / "estimates", res, force=args.force)
    print(summary_table(summary))
    print(f"wrote {out}")
    return 0


def flight_summary(flight: Flight, t0: float) -> dict[str, Any]:
    """Events, how each was found, and the phases (times in the log's clock)."""
    return {"events": {k: v - t0 for k, v in flight.events.items()}, "how": dict(flight.how),
            "phases": [{"name": p.name, "t0": p.t0 - t0, "t1": p.t1 - t0,
                        "steady": None if p.steady is None else [p.steady[0] - t0, p.steady[1] - t0]}
                       for p in flight.phases]}


def phases_summary(series: SampleSeries, parts: list[Any], cfg: Any, reference: dict[str, Any] | None,
                   t0: float) -> dict[str, Any]:
    """Per steady phase: resets, NIS, the descent rate against the 3 s barometric derivative."""
    b = series.baro
    ref_v = descent_reference(b.t, b.pressure_pa)
    sensors = FUSED[cfg.mode][:3]
    out = {}
    for phase, system, res in parts:
        out[phase.name] = phase_metrics(phase, system, res, b.t, ref_v, sensors=sensors, epoch_s=t0,
                                        band_probability=cfg.health.band_probability, logger=reference)
        if series.imu.t.size and phase.steady is not None:
            out[phase.name].update(imu_rates(series, system, *phase.steady))
    return out


FUSED = {"imu_baro": ("accel", "gyro", "baro", "orientation"), "baro_only": ("baro",),
         "imu_only": ("accel", "gyro", "orientation")}


def only_fused(summary: dict[str, Any], mode: str) -> dict[str, Any]:
    """The per-sensor blocks of ``summary`` restricted to the sensors ``mode`` fuses (a baro-only
    run does not report IMU samples it never used)."""
    keep = FUSED[mode]
    out = dict(summary)
    for key in ("samples", "rejected", "rejected_by_reason", "nis_in_band_fraction"):
        if key in out:
            out[key] = {k: v for k, v in out[key].items() if k in keep}
    return out


def _fraction(v: float | None) -> str:
    """A fraction as printed: two decimals, "-" when there is none (no 10 s block)."""
    return "-" if v is None or not math.isfinite(v) else f"{v:.2f}"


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
                    if v is not None and math.isfinite(v))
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
    for name, p in summary.get("phases", {}).items():
        nis = ", ".join(f"{k} {v:.2f}" for k, v in p["nis_in_band_fraction"].items() if v is not None)
        lines.append(f"phase {name} ({p['steady_s'][0]:.1f}..{p['steady_s'][1]:.1f} s, {p['system']}): descent "
                     f"rate median {p['descent_rate_median_mps']:.2f} m/s, vs 3 s baro derivative median "
                     f"error {p['median_error_mps']:+.2f} (|.| {p['median_abs_error_mps']:.2f}), 10 s means "
                     f"within 2 sigma {_fraction(p['ten_s_means_within_2sigma_fraction'])}, resets "
                     f"{p['resets']}, NIS in band {nis}")
        spin = p.get("spin_rate_median_dps")
        if "accel" in p["nis_in_band_fraction"] and spin is not None and spin > PLANAR_SPIN_LIMIT_DPS:
            lines.append(f"  warning: in phase {name} the store spins at a median {spin:.0f} deg/s about its "
                         f"axis (|omega| {p['rate_median_dps']:.0f} deg/s); the pitch-plane model holds below "
                         f"{PLANAR_SPIN_LIMIT_DPS:.0f} deg/s: its IMU innovations and resets there are the "
                         "model's, not the sensors'; `parachute-ros estimate3d` runs the 3-D filter for a "
                         "spinning store")
    for name, w in summary.get("reference", {}).get("windows", {}).items():
        if w.get("estimates"):
            lines.append(f"{name}: descent rate median {w['median_estimate_mps']:.3f} m/s vs "
                         f"logger {w['median_reference_mps']:.3f} m/s (median diff "
                         f"{w['median_diff_mps']:+.3f}, median |diff| "
                         f"{w['median_abs_diff_mps']:.3f})")
    return "\n".join(lines)
