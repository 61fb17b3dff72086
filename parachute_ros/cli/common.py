"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import System, load_system


def add_system_arguments(parser: argparse.ArgumentParser, *, default: str = "default") -> None:
    parser.add_argument("--system", default=default,
                        help=f"system YAML file or preset name in config/systems (default: {default})")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="dotted.key=value",
                        help="override a system field, e.g. --set store.mass_kg=80 (repeatable)")


def system_from_args(args: argparse.Namespace) -> System:
    return load_system(args.system, overrides=list(args.overrides))


def output_path(path: str | Path, *, force: bool, what: str = "output") -> Path:
    """Refuse to overwrite an existing file unless ``force``; create the parent directory."""
    p = Path(path)
    if p.exists() and not force:
        raise ConfigError(f"{what} {str(p)!r} already exists; pass --force to overwrite it")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # a parent that is a file, a read-only file system, ...
        raise ConfigError(f"{what} {str(p)!r}: cannot create {str(p.parent)!r} ({err.strerror or err})") from err
    return p


def add_bag_output_arguments(parser: argparse.ArgumentParser) -> None:
    """--out, --storage, --no-compress and --force of the commands that write a bag."""
    parser.add_argument("--out", required=True, help="bag directory to write")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage format (default mcap)")
    parser.add_argument("--no-compress", action="store_true", help="do not zstd-compress MCAP chunks")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output bag")


def print_bag_written(path: object, counts: Mapping[str, int], *, storage: str, size_bytes: int,
                      notes: list[str] | tuple[str, ...] = ()) -> None:
    """The closing lines of a bag-writing command: notes, messages per topic, path and size."""
    for note in notes:
        print(f"note: {note}")
    for topic, count in counts.items():
        print(f"  {topic:24s} {count:7d} messages")
    print(f"wrote {path} ({storage}, {size_bytes / 1e6:.2f} MB)")
