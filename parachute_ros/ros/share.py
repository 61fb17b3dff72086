"""The installed share folder of parachute_ros, found through the ament index.

On a colcon install (``source install/setup.bash``) the configuration lives in
``<prefix>/share/parachute_ros/config``, found with ``ament_index_python`` from
``AMENT_PREFIX_PATH``. The physics core must not import ROS packages, so it cannot ask the
index itself: :func:`use_installed_config` runs in the nodes' ``main``
and, unless ``$PARACHUTE_ROS_CONFIG`` is set, points the core's lookup
(:func:`parachute_ros.core.paths.config_dir`, which honours that variable first) at the indexed
share. Without an index (a pip/venv install, the source tree) nothing changes and the core's
own search order applies (source tree, ``<sys.prefix>/share/parachute_ros/config``).
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = "parachute_ros"
CONFIG_ENV = "PARACHUTE_ROS_CONFIG"


def package_share(package: str = PACKAGE) -> Path | None:
    """``share/<package>`` of the ament index, or None (not indexed, or no AMENT_PREFIX_PATH)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError, ValueError):
        return None


def use_installed_config() -> Path | None:
    """Point ``$PARACHUTE_ROS_CONFIG`` at the indexed share's config (returned) unless it is set
    or there is none."""
    if os.environ.get(CONFIG_ENV):
        return None
    share = package_share()
    config = share / "config" if share is not None else None
    if config is None or not (config / "systems").is_dir():
        return None
    os.environ[CONFIG_ENV] = str(config)
    return config
