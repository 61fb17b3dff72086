"""``parachute-ros``: one entry point, one module per subcommand.

Each subcommand lives in ``parachute_ros/cli/<module>.py`` and defines
``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported only when their command
runs, so ``parachute-ros simulate`` never pays for rclpy.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from parachute_ros.core.errors import ParachuteError

# command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("simulate", "simulate a descent, write CSV (and a plot)"),
    "sweep": ("sweep", "parametric study: vary parameters, compare speed, period, damping"),
    "stability": ("stability", "linear stability: trim, cubic roots, Routh-Hurwitz margins"),
    "root-locus": ("root_locus", "root loci over CN_alpha for a varied parameter"),
    "make-bag": ("make_bag", "simulate a drop test and write a rosbag2 (mcap or sqlite3)"),
    "import-altos": ("import_altos", "convert an Altus Metrum AltOS CSV export into a bag"),
    "import-csv": ("import_csv", "convert any logger CSV into a bag with a column mapping"),
    "play": ("play", "publish a bag over ROS 2 with /clock"),
    "record": ("record", "record live ROS 2 topics into a bag"),
    "estimate": ("estimate", "run the UKF offline on a bag; CSV, MCAP, plots, summary"),
    "campaign": ("campaign", "estimate many bags on dask.distributed; one table per (bag, phase)"),
    "montecarlo": ("montecarlo", "seeded synthetic drops on dask.distributed: ensemble NEES, RMS spread"),
    "estimate3d": ("estimate3d", "run the 3-D quaternion UKF offline on a (spinning) bag; CSV, summary"),
    "identify": ("identify", "identify CN_alpha, CT0, k11, k33, tau from drop bags, with errors and margins"),
    "calibrate": ("calibrate", "sensor noise, gyro bias, IMU mounting and saturation from a log"),
    "up": ("up", "start both nodes, optionally play a bag through them and record"),
    "demo": ("demo", "the main job on the built-in default"),
    "warmup": ("warmup", "compile and cache the numba kernels (make runs it after installing)"),
}


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = argparse.ArgumentParser(prog="parachute-ros", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers = {}
    for name, (_, helptext) in COMMANDS.items():
        subparsers[name] = sub.add_parser(name, help=helptext, description=helptext)
    return parser, subparsers


def main(argv: Sequence[str] | None = None) -> int:
    parser, subparsers = build_parser()
    args_list = list(sys.argv[1:] if argv is None else argv)
    if not args_list or args_list[0] in ("-h", "--help") or args_list[0] not in COMMANDS:
        if args_list and args_list[0] not in ("-h", "--help"):
            parser.print_help(sys.stderr)
            print(f"\nparachute-ros: unknown command {args_list[0]!r}", file=sys.stderr)
            return 2
        parser.print_help()
        return 0
    name = args_list[0]
    module_name, _ = COMMANDS[name]
    try:
        module = importlib.import_module(f"parachute_ros.cli.{module_name}")
    except ModuleNotFoundError as err:
        if err.name and err.name.startswith("parachute_ros.cli"):
            print(f"parachute-ros: command {name!r} is not available in this build", file=sys.stderr)
            return 2
        raise
    sp = subparsers[name]
    module.add_arguments(sp)
    args = sp.parse_args(args_list[1:])
    try:
        return int(module.run(args) or 0)
    except ParachuteError as err:
        print(f"parachute-ros {name}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"parachute-ros {name}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
