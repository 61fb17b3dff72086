"""``parachute-ros demo``: the main job on the built-in default system, end to end.

By default the store spins and cones, as real stores under parachutes do (360 deg/s about its
axis, 15 deg of initial coning: ``--spin-rate-dps``, ``--coning-deg``), and the estimator runs the
3-D quaternion UKF (``node.model: spatial``); ``--planar`` gives the pitch-plane drop and filter.

1. simulate the default descent (hemispherical canopy, variable apparent mass; the 3-D model when
   it spins), print the summary table, write ``run.csv`` and ``run.png``;
2. make a synthetic drop bag of the same system with consumer-grade sensors (``drop/``, MCAP;
   IMU 100 Hz, barometer 25 Hz, ground truth);
3. start ``descent_estimator`` and ``stability_margins`` as processes, play the bag live over DDS
   (``/clock``, ``--rate``), record every output topic into ``live/`` (MCAP);
4. print the summary (RMS errors of the live estimates against the truth, the final stability
   margins at the current altitude and at ground level, the diagnostics at the end of the replay, the coverage:
   the played samples that yielded an estimate, :mod:`parachute_ros.ros.coverage`), write
   ``live.png`` and ``summary.json``; exit status 3 when more than 1 % yielded none.

The ROS processes run on a private DDS domain (a random ``ROS_DOMAIN_ID`` and localhost
discovery) unless ``ROS_DOMAIN_ID`` is set. Takes about a minute (``--bag-duration 40 --rate 1``).
"""

from __future__ import annotations

import argparse
import math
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
from parachute_ros.core.simulation.simulate3d import ALL_COLUMNS, Options3D, simulate3d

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
    parser.add_argument("--spin-rate-dps", type=float, default=360.0,
                        help="spin about the store's upward axis at release, deg/s (default 360)")
    parser.add_argument("--coning-deg", type=float, default=15.0, help="initial coning, deg (default 15)")
    parser.add_argument("--planar", action="store_true",
                        help="the pitch-plane drop (no spin, no coning) and the planar filter")
    parser.add_argument("--no-ros", action="store_true", help="only the simulation (steps 1)")
    parser.add_argument("--force", action="store_true", help="overwrite files in --out")


def _spin(args: argparse.Namespace) -> Options3D | None:
    """The 3-D options of the drop, or None for the planar one."""
    if args.planar:
        return None
    for name in ("spin_rate_dps", "coning_deg"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise ConfigError(f"--{name.replace('_', '-')} must be finite, got {v!r}")
    return Options3D(spin_rate_dps=args.spin_rate_dps, coning_deg=args.coning_deg)


def _simulate(system_name: str, out: Path, duration: float, spin: Options3D | None) -> None:
    system = load_system(system_name)
    what = "" if spin is None else f" spinning {spin.spin_rate_dps:g} deg/s, coning {spin.coning_deg:g} deg"
    print(f"simulating {system.name!r}{what} for {duration:g} s ...", flush=True)
    opts = SimulationOptions(duration_s=duration, altitude_m=1000.0, initial_pitch_deg=10.0)
    result = simulate(system, opts) if spin is None else simulate3d(system, opts, spin)
    write_csv(out / "run.csv", result.columns, header_lines=header_lines(result),
              order=COLUMNS if spin is None else ALL_COLUMNS)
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


def _pipeline(system_name: str, out: Path, *, bag_duration: float, rate: float, spin: Options3D | None) -> int:
    from parachute_ros.bag.reader import read_truth
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.sensors.models import load_sensor_profile
    from parachute_ros.ros import recording
    from parachute_ros.ros.coverage import MAX_LOST_FRACTION
    from parachute_ros.ros.launcher import Pipeline, PipelineOptions

    system = load_system(system_name)
    bag, live = out / "drop", out / "live"
    what = "" if spin is None else f", spinning {spin.spin_rate_dps:g} deg/s, coning {spin.coning_deg:g} deg"
    print(f"making a {bag_duration:g} s synthetic drop bag (consumer IMU 100 Hz, barometer 25 Hz{what}) ...",
          flush=True)
    make_drop_bag(system, load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=bag_duration, imu_rate_hz=100.0, baro_rate_hz=25.0, force=True,
                                 spin_rate_dps=None if spin is None else spin.spin_rate_dps,
                                 coning_deg=None if spin is None else spin.coning_deg))
    _private_domain()
    print(f"replaying it live through descent_estimator ({'pitch-plane' if spin is None else '3-D'} filter) and "
          f"stability_margins at rate {rate:g} (ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}), recording to "
          f"{live} ...", flush=True)
    pipeline = Pipeline(PipelineOptions(bag=str(bag), rate=rate, record=str(live), force=True, system=system_name,
                                        model="pitch_plane" if spin is None else "spatial",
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
    statuses = recording.last_statuses(live, until_ns=recording.last_input_ns(live))  # not the silence after it
    last = reports[-1][1] if reports else None
    lines = recording.summary_lines(errors, int(est["t"].size), last, ground[-1][1] if ground else None, statuses)
    cov = pipeline.coverage()
    if cov is not None:
        lines += cov.lines()
    print("\n".join(lines))
    recording.plot(est, truth, reports, out / "live.png", spatial=spin is not None)
    (out / "summary.json").write_text(strict_dumps({
        "filter": "pitch_plane" if spin is None else "spatial",
        "drop": None if spin is None else {"spin_rate_dps": spin.spin_rate_dps, "coning_deg": spin.coning_deg},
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
    spin = _spin(args)
    _simulate(args.system, out, args.duration, spin)
    if args.no_ros:
        return 0
    return _pipeline(args.system, out, bag_duration=args.bag_duration, rate=args.rate, spin=spin)
