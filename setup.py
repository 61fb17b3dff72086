"""Minimal shim: colcon's ament_python build still calls setup.py; metadata lives in pyproject.toml.

The data files reproduce the ament layout: the package marker in the resource index,
package.xml, the shipped configuration under share/parachute_ros/config and the launch files
under share/parachute_ros/launch (where ``ros2 launch parachute_ros <file>`` looks).
"""

from pathlib import Path

from setuptools import setup

HERE = Path(__file__).resolve().parent


def _config_files() -> list[tuple[str, list[str]]]:
    out: dict[str, list[str]] = {}
    for path in sorted((HERE / "config").rglob("*")):
        if path.is_file():
            rel = path.relative_to(HERE)
            out.setdefault(str(Path("share/parachute_ros") / rel.parent), []).append(str(rel))
    return sorted(out.items())


setup(
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/parachute_ros"]),
        ("share/parachute_ros", ["package.xml"]),
        ("share/parachute_ros/launch", sorted(str(p.relative_to(HERE)) for p in (HERE / "launch").glob("*.launch.*"))),
        *_config_files(),
    ],
)
