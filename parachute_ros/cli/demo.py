"""``parachute-ros demo``: the main job on the built-in default system, end to end.

1. simulate the default descent (hemispherical canopy, variable apparent mass), print the summary
   table, write ``run.csv`` and ``run.png``;
2. make a synthetic drop bag of the same system with consumer-grade sensors (``drop/``, MCAP;
   IMU 100 Hz, barometer 25 Hz, ground truth);
3. start ``descent_estimator`` and ``stability_margins`` as processes, play the bag live over DDS
   (``/clock``, ``--rate``), record every output topic into ``live/`` (MCAP);
4. print the summary (RMS errors of the live estimates against the truth, the final stability
   margins at the current altitude and at ground level, the final diagnostics, the coverage:
   the played samples that yielded an estimate, :mod:`parachute_ros.ros.coverage`), write
   ``live.png`` and ``summary.json``; exit status 3 when more than 1 % yielded none.

The ROS processes run on a private DDS domain (a random ``ROS_DOMAIN_ID`` and localhost
discovery) unless ``ROS_DOMAIN_ID`` is set. Takes about a minute (``--bag-duration 40 --rate 1``).
"""

from __future__ import annotations

import argparse
import os
import random
from pathlib import Path

from parachute_ros.cli.simulate import header_lines, plot
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import load_system
from parachute_ros.core.paths import config_dir
from parachute_ros.core.simulation.analysis import summarize
from parachute_ros.core.simulation.io import strict_dumps, write_csv
from parachute_ros.core.simulation.simulate import COLUMNS, SimulationOptions, simulate

EXIT_SAMPLES_LOST = 3  # as parachute-ros up: more than 1 % of the replayed samples yielded no estimate
SETTLE_S = 5.0  # s of filter time left out of the RMS errors (convergence from the steady-descent start)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--system", default="default", help="system file or preset (default: default)")
    parser.add_argument("--out", default="demo_out", help="output directory (default: demo_out)")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s (default 60)")
    parser.add_argument("--bag-duration", type=float, default=40.0,
                        help="length of the synthetic drop replayed through the nodes, s (default 40)")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="playback speed of the replay (default 1: the filter needs ~3 ms per IMU sample, "
                             "faster replays on 2 cores make the node shed samples)")
    parser.add_argument("--no-ros", action="store_true", help="only the simulation (steps 1)")
    parser.add_argument("--force", action="store_true", help="overwrite files in --out")


def _simulate(system_name: str, out: Path, duration: float) -> None:
    system = load_system(system_name)
    print(f"simulating {system.name!r} for {duration:g} s ...", flush=True)
    result = simulate(system, SimulationOptions(duration_s=duration, altitude_m=1000.0, initial_pitch_deg=10.0))
    write_csv(out / "run.csv", result.columns, header_lines=header_lines(result), order=COLUMNS)
    plot(result, out / "run.png")
    print(summarize(result).table())
    print(f"wrote {out / 'run.csv'} and {out / 'run.png'}", flush=True)


def _private_domain() -> None:
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 100))
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _estimator_params(out: Path) -> list[str]:
    """config/estimator.yaml (+ the node's file); the filter's defaults if the former is absent."""
    shipped = config_dir() / "estimator.yaml"
    if shipped.is_file():
        return [str(shipped), str(config_dir() / "estimator_node.yaml")]
    import yaml

    from parachute_ros.core.estimation import EstimatorConfig

    path = out / "estimator_defaults.yaml"
    path.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    print(f"note: {shipped} not found; using the filter's defaults ({path})")
    return [str(path), str(config_dir() / "estimator_node.yaml")]


def _pipeline(system_name: str, out: Path, *, bag_duration: float, rate: float) -> int:
    from parachute_ros.bag.reader import read_truth
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.sensors.models import load_sensor_profile
    from parachute_ros.ros import recording
    from parachute_ros.ros.coverage import MAX_LOST_FRACTION
    from parachute_ros.ros.launcher import Pipeline, PipelineOptions

    system = load_system(system_name)
    bag, live = out / "drop", out / "live"
    print(f"making a {bag_duration:g} s synthetic drop bag (consumer IMU 100 Hz, barometer 25 Hz) ...", flush=True)
    make_drop_bag(system, load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=bag_duration, imu_rate_hz=100.0, baro_rate_hz=25.0, force=True))
    _private_domain()
    print(f"replaying it live through descent_estimator and stability_margins at rate {rate:g} "
          f"(ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}), recording to {live} ...", flush=True)
    pipeline = Pipeline(PipelineOptions(bag=str(bag), rate=rate, record=str(live), force=True, system=system_name,
                                        estimator_params=_estimator_params(out), quiet=True))
    code = pipeline.run()
    if code != 0 or not (live / "metadata.yaml").is_file():
        raise ConfigError(f"the live pipeline failed (exit codes {pipeline.exit_codes})")
    est = recording.read_estimates(live)
    if "t" not in est:
        raise ConfigError(f"no estimates were recorded in {live}")
    truth = read_truth(bag)
    errors = recording.rms_errors(est, truth, settle_s=SETTLE_S) if truth is not None else {}
    reports = recording.read_reports(live)
    ground = recording.read_reports(live, "/stability/ground/report")
    statuses = recording.last_statuses(live)
    last = reports[-1][1] if reports else None
    lines = recording.summary_lines(errors, int(est["t"].size), last, ground[-1][1] if ground else None, statuses)
    cov = pipeline.coverage()
    if cov is not None:
        lines += cov.lines()
    print("\n".join(lines))
    recording.plot(est, truth, reports, out / "live.png")
    (out / "summary.json").write_text(strict_dumps({
        "estimates": int(est["t"].size), "coverage": cov.as_dict() if cov is not None else None,
        "ready_after_s": pipeline.ready_after_s, "rms_errors": errors, "settle_s": SETTLE_S,
        "stability_current": last, "stability_ground": ground[-1][1] if ground else None,
        "diagnostics": {k: {"level": v[0], "message": v[1]} for k, v in statuses.items()},
        "exit_codes": pipeline.exit_codes}, indent=2))
    print(f"wrote {bag}, {live}, {out / 'live.png'} and {out / 'summary.json'}")
    if cov is not None and not cov.ok:
        print(f"error: the replay lost {100 * cov.lost_fraction:.2f} % of its samples (more than "
              f"{100 * MAX_LOST_FRACTION:g} %)")
        return EXIT_SAMPLES_LOST
    return 0


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    products = [out / n for n in ("run.csv", "run.png", "live.png", "summary.json")]
    if not args.force and any(p.exists() for p in products):
        raise ConfigError(f"output directory {str(out)!r} already has results; pass --force")
    if not args.rate > 0:
        raise ConfigError(f"--rate must be > 0, got {args.rate!r}")
    out.mkdir(parents=True, exist_ok=True)
    _simulate(args.system, out, args.duration)
    if args.no_ros:
        return 0
    return _pipeline(args.system, out, bag_duration=args.bag_duration, rate=args.rate)
