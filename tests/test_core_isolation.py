"""The physics core never imports rclpy or ROS message packages."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

CORE = Path(__file__).resolve().parents[1] / "parachute_ros" / "core"
FORBIDDEN = ("rclpy", "sensor_msgs", "nav_msgs", "std_msgs", "geometry_msgs", "diagnostic_msgs",
             "rosgraph_msgs", "std_srvs", "builtin_interfaces", "rosbags", "ament_index_python",
             "parachute_ros_interfaces", "tf2_msgs", "visualization_msgs", "launch", "launch_ros")


def test_core_sources_import_no_ros() -> None:
    offenders = []
    for path in CORE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in FORBIDDEN]
    assert offenders == []


def test_importing_every_core_module_loads_no_ros_package() -> None:
    modules = sorted(
        "parachute_ros.core." + ".".join(p.relative_to(CORE).with_suffix("").parts)
        for p in CORE.rglob("*.py") if p.name != "__init__.py"
    )
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    assert len(modules) >= 10
