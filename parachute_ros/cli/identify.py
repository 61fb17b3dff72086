"""``parachute-ros identify``: the canopy's dCN/dalpha, CT0, k11, k33, tau (and z_c) from drop bags.

A prediction-error method (``parachute_ros.core.identification``): the parameters set the
system, the UKF runs over the bag(s), and the sum of the innovations' NIS is minimised (bounded
trust-region least squares); standard errors, correlations and the identifiability statement
come from the Fisher information of the innovations. Writes into ``--out DIR``:
``identified.yaml`` (a system file for simulate / stability / estimate), ``identification.json``
(``parameters`` {name: {value, std, identifiable}}, ``correlation``, ``log_likelihood``,
``samples``, margins, slices, ``descent_rate``: the identified system's steady descent against the
barometer's), ``report.md`` and PNG plots.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from parachute_ros.cli.common import add_system_arguments, output_path
from parachute_ros.core.errors import ConfigError

OUTPUTS = ("identified.yaml", "identification.json", "report.md")
# NIS per dimension above which the model does not describe the data (a consistent fit is ~1;
# model error inflates it a few times; the planar model on a spinning store's IMU gives 1e4-1e5)
MISFIT_NIS = 100.0
SENSORS_OF_MODE = {"imu_baro": {"imu", "baro"}, "imu_only": {"imu"}, "baro_only": {"baro"}}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="+", metavar="BAG", help="input bag(s) of the same canopy")
    add_system_arguments(parser)
    parser.add_argument("--config", help="estimator parameters (config/estimator.yaml layout)")
    parser.add_argument("--mode", choices=("auto", "imu_baro", "baro_only", "imu_only"), default="auto",
                        help="sensors fused; auto: the config's mode where the bag has its sensors, else "
                             "the sensors present (default). baro_only fits ct0 from the descent alone "
                             "(a spinning body's IMU does not follow the pitch-plane model)")
    parser.add_argument("--params", default="cn_alpha,ct0,k11,k33,tau",
                        help="parameters to identify, comma-separated from cn_alpha, ct0, k11, k33, "
                             "tau, z_c (default cn_alpha,ct0,k11,k33,tau)")
    parser.add_argument("--start", type=float, help="ignore samples before this time, s after the first")
    parser.add_argument("--end", type=float, help="ignore samples after this time, s after the first")
    parser.add_argument("--phase", help="identify from the steady window of this flight phase of each bag "
                                        "(drogue, main or descent, detected from the data as estimate does), "
                                        "with a phases system file that phase's system; the sensors "
                                        "calibrated from the log as estimate does")
    parser.add_argument("--sensors", help="with --phase: a sensors file (written by calibrate) instead of "
                                          "the calibration from the log")
    parser.add_argument("--no-calibrate", action="store_true",
                        help="with --phase: do not calibrate the sensors from the log (estimate's --no-calibrate)")
    parser.add_argument("--decimate", type=int, default=16,
                        help="IMU samples averaged per filter step (default 16: 400 Hz -> 25 Hz; "
                             "the barometer is averaged to about the same rate)")
    parser.add_argument("--workers", type=int,
                        help="threads running the independent filter runs of the fit at once (default: "
                             "the cores available, at most 4; 1: serial; the result is the same)")
    parser.add_argument("--tau-per-segment", action="store_true",
                        help="also identify tau per segment of different oscillation amplitude")
    parser.add_argument("--margin-samples", type=int, default=100,
                        help="parameter draws for the sampled margin uncertainty (default 100)")
    parser.add_argument("--altitude", type=float,
                        help="altitude of the stability margins, m MSL (default: mean of the bag)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def _window(series: Any, args: argparse.Namespace) -> Any:
    t = series.t
    if not t.size:
        return series
    t0 = float(t[0])
    lo = -math.inf if args.start is None else t0 + args.start
    hi = math.inf if args.end is None else t0 + args.end
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise ConfigError(f"--end {args.end!r} must be after --start {args.start!r}")
    return series.select((t >= lo) & (t <= hi))


def _config(path: str | None, series: Any, mode: str = "auto") -> Any:
    """The estimator configuration of ``--config`` with ``--mode``; under ``auto`` its mode
    replaced by the one the sensors of the first bag allow when they lack one it needs (a
    barometer-only log runs baro_only). ConfigError when ``mode`` needs a sensor the bag lacks."""
    from parachute_ros.campaign.bag_estimate import estimator_config
    from parachute_ros.core.estimation import load_estimator_config

    cfg = load_estimator_config(path)
    auto = estimator_config(series, config=path)  # the mode of the sensors present
    if mode != "auto":
        if not SENSORS_OF_MODE[mode] <= SENSORS_OF_MODE[auto.mode]:
            raise ConfigError(f"--mode {mode!r}: the bag has only {', '.join(sorted(SENSORS_OF_MODE[auto.mode]))}")
        return cfg.with_updates({"mode": mode})
    return cfg if SENSORS_OF_MODE[cfg.mode] <= SENSORS_OF_MODE[auto.mode] else auto


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from parachute_ros.bag.reader import read_series, read_truth
    from parachute_ros.cli.identify_report import write_outputs
    from parachute_ros.core.identification.parameters import parse_parameters
    from parachute_ros.core.identification.run import identify

    if args.phase is not None and (args.start is not None or args.end is not None):
        raise ConfigError(f"--phase {args.phase!r} selects the phase's steady window; it cannot be "
                          "combined with --start/--end")
    if args.decimate < 1:
        raise ConfigError(f"--decimate: must be >= 1, got {args.decimate!r}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {args.workers!r}")
    names = parse_parameters(args.params)
    out = Path(args.out)
    for n in OUTPUTS:
        output_path(out / n, force=args.force)
    if args.phase is None:
        from parachute_ros.core.model.system_phases import load_phase_systems
        system, phase_systems = load_phase_systems(args.system, overrides=list(args.overrides))
        if phase_systems:
            raise ConfigError(f"--system {args.system!r} holds one system per flight phase "
                              f"({', '.join(phase_systems)}): identify one with --phase NAME")
        series = [_window(read_series(Path(b), missing="skip"), args) for b in args.bags]
        cfg = _config(args.config, series[0], args.mode)
    else:
        from parachute_ros.cli.identify_phase import calibrated, phase_system, phase_window
        system = phase_system(args.system, args.phase, overrides=list(args.overrides))
        series = []
        base: Any = None
        for i, b in enumerate(args.bags):
            full = read_series(Path(b), missing="skip")
            if i == 0:  # the first bag's sensors set the mode, its calibration the noise
                base = _config(args.config, full, args.mode)
            full, cfg_b, system_b, flight, info = calibrated(Path(b), full, base, system, sensors=args.sensors,
                                                             no_calibrate=args.no_calibrate,
                                                             overrides=list(args.overrides))
            if i == 0:  # bags of one canopy and logger
                cfg, system = cfg_b, system_b
                applied = {k: round(v, 6) for k, v in info.get("parameters", {}).items()}
                print(f"{b}: sensors from {info['source']}: {applied or 'nothing applied'}")
            part, (a, z) = phase_window(Path(b), full, args.phase, flight=flight)
            print(f"{b}: phase {args.phase} steady {a:.1f}..{z:.1f} s (log clock), system {system.name}")
            series.append(part)
    truth = read_truth(Path(args.bags[0]))
    truth_pitch = (truth["t"], truth["theta"]) if truth is not None else None
    with tqdm(desc="identify", unit="filter run", leave=False) as bar:
        def progress(what: str) -> None:
            bar.set_postfix_str(what)
            bar.update(1)
        ident = identify(series, system, cfg, names=names, decimation=args.decimate,
                         progress=progress, truth_pitch=truth_pitch, workers=args.workers)
        altitude = ident.extra["mean_altitude_m"] if args.altitude is None else args.altitude
        from parachute_ros.core.identification.margins import margins_with_uncertainty
        margins = margins_with_uncertainty(system, ident.values, ident.fit.fisher.covariance, names,
                                           altitude_m=altitude, samples=args.margin_samples,
                                           progress=lambda: progress("margins"))
        segments = None
        if args.tau_per_segment:
            from parachute_ros.core.identification.segments import tau_per_segment
            segments = tau_per_segment(series[0], system, ident, progress=progress, workers=args.workers)
    doc = write_outputs(out, ident, margins, altitude, segments=segments, plots=not args.no_plots,
                        bags=[str(b) for b in args.bags])
    for name, p in doc["parameters"].items():
        v, s = p["value"], p["std"]
        txt = (f"{v:.5g} +- {s:.2g}" if p["identifiable"] else "not identifiable: " + p["reason"])
        print(f"{name:9s} {txt}")
    print(f"log-likelihood {doc['log_likelihood']:.6g} over {sum(doc['samples'].values())} innovations")
    d = doc["descent_rate"]
    if d:
        print(f"steady descent {d['identified_mps']:.3f} m/s identified ({100 * d['identified_error']:+.1f} %), "
              f"{d['nominal_mps']:.3f} m/s nominal ({100 * d['nominal_error']:+.1f} %), "
              f"{d['measured_mps']:.3f} m/s measured (3 s barometric derivative, median; "
              f"mean rate {d['mean_rate_mps']:.3f} m/s: {100 * d['identified_error_mean_rate']:+.1f} %)")
    if doc["nis_per_dimension"] > MISFIT_NIS and doc["samples"].get("gyro"):
        print(f"warning: the innovations are {doc['nis_per_dimension']:.3g} times their expected size: the "
              "pitch-plane model does not follow this IMU data (a spinning or coning body?); the drag "
              "(ct0) can be identified from the barometer alone: --mode baro_only --params ct0", file=sys.stderr)
    print(f"wrote {out}")
    return 0
