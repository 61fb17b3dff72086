"""``parachute-ros up``: start both nodes, optionally play a bag through them and record.

    parachute-ros up [--bag BAG] [--rate R] [--loop] [--duration S] [--record OUT] [--system S]
                     [--foxglove [PORT]]

Starts ``descent_estimator`` (parameters: config/estimator.yaml + config/estimator_node.yaml)
and ``stability_margins`` (config/stability.yaml) as processes. With ``--bag`` the nodes run on the
bag's ``/clock`` (``use_sim_time``) and the launcher plays the bag once the nodes are up, then
stops everything after the last message (unless ``--loop``). Only ``/imu/data`` and ``/baro`` are played (the
ground truth of synthetic bags stays in the bag). ``--record OUT`` records every output topic
into an MCAP bag. Ctrl-C stops everything cleanly
(player, nodes, recorder last). After a complete replay it prints the coverage (the played IMU and
barometer samples that yielded an estimate, :mod:`parachute_ros.ros.coverage`) and exits with
status 3 when more than 1 % of them yielded none. ``--foxglove [PORT]`` also starts the live
dashboard (:mod:`parachute_ros.ros.foxglove_server`; open ``ws://localhost:8765`` in the Foxglove
app). See :mod:`parachute_ros.ros.launcher`.
"""

from __future__ import annotations

import argparse

from parachute_ros.core.paths import config_dir

EXIT_SAMPLES_LOST = 3  # the replay lost more than coverage.MAX_LOST_FRACTION of its samples


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bag", help="bag to play through the nodes (default: none, wait for live data)")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--loop", action="store_true", help="play the bag in a loop until Ctrl-C")
    parser.add_argument("--duration", type=float, metavar="S", help="play only the first S s of the bag")
    parser.add_argument("--record", metavar="OUT", help="record the outputs into this MCAP bag directory")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --record bag")
    parser.add_argument("--system", help="system YAML or preset for both nodes (default: as in the "
                                         "parameter files)")
    parser.add_argument("--model", choices=("pitch_plane", "spatial"),
                        help="the estimator's filter (node.model): pitch_plane, or spatial for stores that spin "
                             "and cone (default: as in the parameter files)")
    parser.add_argument("--estimator-params", nargs="+", metavar="YAML",
                        default=[str(config_dir() / "estimator.yaml"), str(config_dir() / "estimator_node.yaml")],
                        help="--params-file(s) of descent_estimator (default: config/estimator.yaml "
                             "config/estimator_node.yaml)")
    parser.add_argument("--stability-params", nargs="+", metavar="YAML",
                        default=[str(config_dir() / "stability.yaml")],
                        help="--params-file(s) of stability_margins (default: config/stability.yaml)")
    parser.add_argument("--no-sim-time", action="store_true",
                        help="run the nodes on system time even with --bag")
    parser.add_argument("--quiet", action="store_true", help="only print the nodes' errors")
    parser.add_argument("--status", action=argparse.BooleanOptionalAction, default=None,
                        help="a one-line live status (inputs/s, estimates/s, lost, last estimate, margin) "
                             "updated in place (default: when stderr is a terminal)")
    parser.add_argument("--foxglove", nargs="?", type=int, const=8765, metavar="PORT",
                        help="serve a live Foxglove dashboard on ws://localhost:PORT (default 8765; "
                             "the 'foxglove' extra)")


def run(args: argparse.Namespace) -> int:
    from parachute_ros.core.errors import ConfigError
    from parachute_ros.ros.launcher import Pipeline, PipelineOptions

    if not args.rate > 0:
        raise ConfigError(f"--rate must be > 0, got {args.rate!r}")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration must be > 0, got {args.duration!r}")
    options = PipelineOptions(
        bag=args.bag, rate=args.rate, loop=args.loop, record=args.record, duration=args.duration,
        force=args.force, system=args.system, model=args.model,
        estimator_params=args.estimator_params, stability_params=args.stability_params,
        sim_time=False if args.no_sim_time else None, quiet=args.quiet, foxglove=args.foxglove,
        status=args.status)
    pipeline = Pipeline(options)
    code = pipeline.run()
    cov = pipeline.coverage()
    if cov is not None:
        print("\n".join(cov.lines()), flush=True)
        if not cov.ok and code == 0:
            code = EXIT_SAMPLES_LOST
    return code
