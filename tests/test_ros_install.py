"""The contract ``ros2 run`` / ``ros2 launch parachute_ros ...`` rely on, without ros2cli/colcon.

colcon's ament_python build runs ``setup.py egg_info ... install --prefix <install>
--single-version-externally-managed``; the same command into a temporary prefix must give the
ament layout (package marker in the resource index, package.xml, config and launch files under
share/parachute_ros, executables in lib/parachute_ros per setup.cfg), and the interface package
(built into the same prefix by tools/build_interfaces.py, as colcon's merged install would hold
it) must be indexed with its messages. ament_index_python must find both through
AMENT_PREFIX_PATH, ``<prefix>/lib/parachute_ros/descent_estimator`` (what ``ros2 run`` executes)
must start the node from the installed copy, and the launch files must name only installed
executables and parameter files and declared parameters (``launch`` is not a wheel: the Python
launch file runs against stand-ins of the five launch classes it uses, the XML one is parsed).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from launch_check import check_python_launch, check_xml_launch
from ros_helpers import REPO, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope="module")
def prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("install")
    build, pfx = tmp / "build", tmp / "install"
    build.mkdir()
    res = subprocess.run([sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(build), "build",
                          "--build-base", str(build / "b"), "install", "--prefix", str(pfx), "--record",
                          str(tmp / "files.txt"), "--single-version-externally-managed"],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    res = subprocess.run([sys.executable, "tools/build_interfaces.py", "--prefix", str(pfx), "--build-dir",
                          str(build / "interfaces"), "parachute_ros_interfaces"],
                         cwd=REPO, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr
    return pfx


def _env(pfx: Path) -> dict[str, str]:
    site = pfx / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    # what sourcing <prefix>/setup.bash sets for these two packages
    libs = os.pathsep.join([str(pfx / "lib"), os.environ.get("LD_LIBRARY_PATH", "")])
    return ros_env(AMENT_PREFIX_PATH=str(pfx), PYTHONPATH=str(site), PARACHUTE_ROS_CONFIG="", LD_LIBRARY_PATH=libs)


def test_install_has_the_ament_layout(prefix: Path) -> None:
    assert (prefix / "share/ament_index/resource_index/packages/parachute_ros").is_file()
    assert (prefix / "share/parachute_ros/package.xml").is_file()
    for name in ("estimator.yaml", "estimator_node.yaml", "stability.yaml", "systems/default.yaml"):
        assert (prefix / "share/parachute_ros/config" / name).is_file(), name
    for name in ("parachute.launch.py", "parachute.launch.xml"):  # ros2 launch parachute_ros <name>
        assert (prefix / "share/parachute_ros/launch" / name).is_file(), name
    # the interface package: indexed, its definitions and its Python package in the prefix
    assert (prefix / "share/ament_index/resource_index/packages/parachute_ros_interfaces").is_file()
    assert (prefix / "share/ament_index/resource_index/rosidl_interfaces/parachute_ros_interfaces").is_file()
    for name in ("msg/DescentEstimate.msg", "msg/StabilityMargins.msg", "srv/Reset.srv"):
        assert (prefix / "share/parachute_ros_interfaces" / name).read_text() == (
            REPO / "parachute_ros_interfaces" / name).read_text(), name
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    assert (site / "parachute_ros_interfaces/msg/_descent_estimate.py").is_file()
    for exe in ("descent_estimator", "stability_margins", "managed_descent_estimator"):
        path = prefix / "lib/parachute_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), exe


def test_ament_index_resolves_the_installed_package(prefix: Path) -> None:
    code = ("from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
            "import parachute_ros\n"
            "from parachute_ros.core.paths import config_dir\n"
            "from parachute_ros.ros.share import package_share, use_installed_config\n"
            "from parachute_ros.bag.messages import interface_share\n"
            "import parachute_ros_interfaces.msg as m\n"
            "print(get_package_prefix('parachute_ros'))\n"
            "print(get_package_share_directory('parachute_ros'))\n"
            "print(parachute_ros.__file__)\n"
            "print(config_dir())\n"
            "print(use_installed_config())\n"
            "print(get_package_share_directory('parachute_ros_interfaces'))\n"
            "print(interface_share())\n"
            "print(m.__file__)\n"
            "print(m.DescentEstimate(altitude=812.5).altitude)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(prefix),
                         cwd="/", timeout=60)
    assert res.returncode == 0, res.stderr
    pkg_prefix, share, module, config, indexed, iface, iface_share, iface_module, value = res.stdout.split()
    assert Path(pkg_prefix) == prefix
    assert Path(share) == prefix / "share/parachute_ros"
    assert Path(module).is_relative_to(prefix)  # the installed copy, not the source tree
    assert Path(config) == prefix / "share/parachute_ros/config"
    assert Path(indexed) == prefix / "share/parachute_ros/config"  # the nodes' lookup through the index
    assert Path(iface) == Path(iface_share) == prefix / "share/parachute_ros_interfaces"
    assert Path(iface_module).is_relative_to(prefix) and value == "812.5"


def test_the_installed_executable_starts_the_node(prefix: Path, tmp_path: Path) -> None:
    """The installed node starts, keeps spinning while its warm-up compiles, and stops on Ctrl-C.

    A fresh prefix has a cold numba cache: the start-up warm-up compiles the filter step for
    25-90 s. It used to run in the main thread: no callback ran meanwhile (no /diagnostics) and a
    SIGINT waited for llvmlite (10.6 s measured for one 15 s after start-up; the cause of an
    earlier CI failure). Diagnostics must now flow during the compile and Ctrl-C stop it at once.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from nodes_harness import Listener

    share = prefix / "share/parachute_ros/config"
    params = ["--params-file", str(share / "estimator_node.yaml")]
    if (share / "estimator.yaml").is_file():
        params = ["--params-file", str(share / "estimator.yaml"), *params]
    log = tmp_path / "node.log"
    listener = Listener("install_probe")
    listener.subscribe("/diagnostics", DiagnosticArray)
    try:
        with log.open("w") as fh:
            proc = subprocess.Popen([str(prefix / "lib/parachute_ros/descent_estimator"), "--ros-args", *params],
                                    stdout=fh, stderr=subprocess.STDOUT, env=_env(prefix), cwd="/")
            try:
                deadline = time.monotonic() + 30.0
                while "outputs under /estimate/" not in log.read_text() and time.monotonic() < deadline:
                    assert proc.poll() is None, log.read_text()
                    time.sleep(0.1)
                assert "system 'default', mode 'imu_baro'" in log.read_text()
                listener.wait_for(lambda: len(listener.get("/diagnostics")) >= 3, 20.0, "3 /diagnostics messages")
                warmed = "filter warmed up" in log.read_text()
            finally:
                proc.send_signal(signal.SIGINT)
                t_int = time.monotonic()
                code = proc.wait(timeout=60)
                stop_s = time.monotonic() - t_int
    finally:
        listener.close()
    text = log.read_text()
    assert code == 0, text
    assert not warmed, f"the cold warm-up ended before 3 diagnostics had been published:\n{text}"
    assert stop_s < 5.0, f"stopped {stop_s:.1f} s after SIGINT:\n{text}"


def test_the_launch_files_name_installed_executables_files_and_declared_parameters(prefix: Path) -> None:
    share = prefix / "share/parachute_ros/launch"
    nodes = check_python_launch(share / "parachute.launch.py", prefix)
    assert [n["executable"] for n in nodes] == ["descent_estimator", "stability_margins"]
    est = nodes[0]
    assert [Path(f) for f in est["files"]] == [prefix / "share/parachute_ros/config" / n
                                               for n in ("estimator.yaml", "estimator_node.yaml")]
    assert est["overrides"] == {"use_sim_time": "false", "system": "default", "node.model": "pitch_plane"}
    assert est["remappings"] == [("imu/data", "imu/data"), ("baro", "baro"), ("estimate", "estimate")]
    assert check_xml_launch(share / "parachute.launch.xml", prefix) == nodes  # the twin: the same nodes
