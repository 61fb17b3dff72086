"""Locating the shipped configuration files (``config/``) and resolving preset names."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from parachute_ros.core.errors import ConfigError


def config_dir() -> Path:
    """Directory of the shipped configuration.

    Search order: ``$PARACHUTE_ROS_CONFIG``; the source tree (editable install); the data files of
    a pip or colcon install (``<prefix>/share/parachute_ros/config``).
    """
    env = os.environ.get("PARACHUTE_ROS_CONFIG")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[2] / "config")
    candidates.append(Path(sys.prefix) / "share" / "parachute_ros" / "config")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / "parachute_ros" / "config")
    for c in candidates:
        if (c / "systems").is_dir():
            return c
    raise ConfigError(
        "cannot find the parachute_ros config directory; set PARACHUTE_ROS_CONFIG "
        f"(looked in {[str(c) for c in candidates]})"
    )


def resolve(name_or_path: str | os.PathLike[str], kind: str) -> Path:
    """A path as given if it exists, else the preset ``config/<kind>/<name>.yaml``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    for suffix in (".yaml", ".yml", ".csv"):
        cand = config_dir() / kind / f"{p.name}{suffix}" if not p.suffix else config_dir() / kind / p.name
        if cand.is_file():
            return cand
    available = sorted(f.stem for f in (config_dir() / kind).glob("*.y*ml"))
    raise ConfigError(
        f"{kind}: no file {str(name_or_path)!r} and no preset of that name; presets: {available}"
    )
