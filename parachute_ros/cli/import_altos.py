"""``parachute-ros import-altos``: convert an Altus Metrum AltOS CSV export into a bag.

Topics and conventions: ``msg_docs/bags.md`` (section "AltOS imports") and
:mod:`parachute_ros.bag.altos`.
"""

from __future__ import annotations

import argparse
import datetime as dt

from parachute_ros.bag.altos import import_altos
from parachute_ros.cli.common import add_bag_output_arguments, print_bag_written


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("csv", help="AltOS CSV export (e.g. ...-TeleMetrum.csv)")
    add_bag_output_arguments(parser)
    parser.add_argument("--epoch", type=float,
                        help="UTC time of AltOS time 0, s since 1970 (default: from the GPS columns, else 0)")


def run(args: argparse.Namespace) -> int:
    res = import_altos(args.csv, args.out, storage=args.storage, force=args.force, epoch_s=args.epoch,
                       compress=not args.no_compress)
    when = dt.datetime.fromtimestamp(res.epoch_ns / 1e9, tz=dt.UTC).isoformat()
    print(f"{res.rows} rows, {res.unique_times} unique times ({res.rows - res.unique_times} repeated GPS rows "
          f"dropped); epoch {when}")
    print_bag_written(res.path, res.counts, storage=args.storage, size_bytes=res.size_bytes, notes=res.notes)
    return 0
