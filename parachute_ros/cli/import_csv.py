"""``parachute-ros import-csv``: convert any logger CSV into a bag with a YAML column mapping.

Mapping format: ``config/import_maps/example.yaml`` and :mod:`parachute_ros.bag.csv_import`.
"""

from __future__ import annotations

import argparse

from parachute_ros.bag.csv_import import import_csv
from parachute_ros.cli.common import add_bag_output_arguments, print_bag_written
from parachute_ros.core.paths import resolve


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("csv", help="logger CSV file")
    parser.add_argument("--map", required=True, dest="mapping",
                        help="YAML column mapping, or the name of a shipped map in config/import_maps "
                             "(firm; example: config/import_maps/example.yaml)")
    add_bag_output_arguments(parser)


def run(args: argparse.Namespace) -> int:
    res = import_csv(args.csv, resolve(args.mapping, "import_maps"), args.out, storage=args.storage, force=args.force,
                     compress=not args.no_compress)
    print(f"{res.rows} rows")
    print_bag_written(res.path, res.counts, storage=args.storage, size_bytes=res.size_bytes, notes=res.notes)
    return 0
