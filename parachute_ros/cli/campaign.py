"""``parachute-ros campaign``: ``estimate`` on many bags on dask.distributed, one table.

``parachute-ros campaign BAGS... --out DIR`` (the same ``--system``/``--set``/``--config``/
``--param``/``--mode`` for every bag) or ``parachute-ros campaign --manifest campaign.yaml --out
DIR`` (per bag and per phase settings: :mod:`parachute_ros.campaign.manifest`). The bags run on a
local cluster of ``--workers`` processes (default: one per CPU) or on an existing cluster
(``--scheduler tcp://host:8786``), one task per bag. Writes into DIR: ``campaign.parquet`` (or
``campaign.csv`` without pyarrow; one row per (bag, phase), columns in
:mod:`parachute_ros.campaign.rows`), ``plots/descent_rate.png``, ``plots/damping_ratio.png`` and
``results/`` (each bag's rows with the hash of its inputs: a rerun skips the bags whose inputs did
not change). A bag that fails has its error in its row; the others complete. Exit status 0 when
every bag ran, 1 when some failed (the table is written either way).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from parachute_ros.cli.common import add_system_arguments
from parachute_ros.core.errors import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="*", metavar="BAG", help="bags (directories, .mcap or .db3)")
    parser.add_argument("--manifest", help="campaign manifest YAML (instead of BAG arguments)")
    add_system_arguments(parser)
    parser.add_argument("--config", help="estimator parameters (config/estimator.yaml layout)")
    parser.add_argument("--param", action="append", default=[], metavar="name=value",
                        help="override an estimator parameter, e.g. --param baro.noise_std=25")
    parser.add_argument("--mode", default="auto", choices=("auto", "imu_baro", "baro_only", "imu_only"),
                        help="sensors fused; auto: from the topics present (default)")
    parser.add_argument("--convergence-time", type=float, default=5.0,
                        help="RMS, NEES and the descent statistics after this many s (default 5)")
    parser.add_argument("--out", required=True, help="output directory (results are kept there)")
    add_cluster_arguments(parser)
    parser.add_argument("--no-plots", action="store_true", help="do not write the summary plots")
    parser.add_argument("--csv", action="store_true", help="write campaign.csv even when pyarrow is there")


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, help="local worker processes (default: one per CPU)")
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing dask cluster, e.g. tcp://host:8786")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from parachute_ros.campaign.cluster import open_client
    from parachute_ros.campaign.manifest import bags_from_arguments, load_manifest, parse_assignments
    from parachute_ros.campaign.runner import run_campaign
    from parachute_ros.campaign.table import plot_summary, printed_table, write_table

    if args.manifest and args.bags:
        raise ConfigError("give either BAG arguments or --manifest, not both")
    if args.manifest:
        bags = load_manifest(args.manifest)
    elif args.bags:
        bags = bags_from_arguments(args.bags, system=args.system, overrides=parse_assignments(args.overrides, "--set"),
                                   config=args.config, params=parse_assignments(args.param, "--param"),
                                   mode=args.mode, convergence_time_s=args.convergence_time)
    else:
        raise ConfigError("no bags: give BAG arguments or --manifest FILE")
    out = Path(args.out)
    with open_client(workers=args.workers, scheduler=args.scheduler) as client:
        result = run_campaign(bags, out, client, progress=not args.quiet)
    table = write_table(result.rows, out, parquet=False if args.csv else None)
    if not args.no_plots:
        plot_summary(result.rows, out / "plots")
    print(printed_table(result.rows))
    print(f"{len(bags)} bags: {len(result.computed)} run, {len(result.reused)} unchanged (stored results), "
          f"{len(result.failed)} failed")
    for label in result.failed:
        errors = sorted({r["error"] for r in result.rows if r["bag"] == label and r["error"]})
        print(f"failed: {label}: {'; '.join(errors)}", file=sys.stderr)
    print(f"wrote {table}")
    return 1 if result.failed else 0
