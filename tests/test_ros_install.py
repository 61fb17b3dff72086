"""The contract ``ros2 run parachute_ros descent_estimator`` relies on, without ros2cli/colcon.

colcon's ament_python build runs ``setup.py egg_info ... install --prefix <install>
--single-version-externally-managed``; the same command into a temporary prefix must give the
ament layout (package marker in the resource index, package.xml and config under
share/parachute_ros, executables in lib/parachute_ros per setup.cfg), ament_index_python must
find the package through AMENT_PREFIX_PATH, and ``<prefix>/lib/parachute_ros/descent_estimator``
(what ``ros2 run`` executes) must start the node from the installed copy.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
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
    return pfx


def _env(pfx: Path) -> dict[str, str]:
    site = pfx / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    return ros_env(AMENT_PREFIX_PATH=str(pfx), PYTHONPATH=str(site), PARACHUTE_ROS_CONFIG="")


def test_install_has_the_ament_layout(prefix: Path) -> None:
    assert (prefix / "share/ament_index/resource_index/packages/parachute_ros").is_file()
    assert (prefix / "share/parachute_ros/package.xml").is_file()
    for name in ("estimator_node.yaml", "stability.yaml", "systems/default.yaml"):
        assert (prefix / "share/parachute_ros/config" / name).is_file(), name
    for exe in ("descent_estimator", "stability_margins"):
        path = prefix / "lib/parachute_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), exe


def test_ament_index_resolves_the_installed_package(prefix: Path) -> None:
    code = ("from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
            "import parachute_ros\n"
            "from parachute_ros.core.paths import config_dir\n"
            "print(get_package_prefix('parachute_ros'))\n"
            "print(get_package_share_directory('parachute_ros'))\n"
            "print(parachute_ros.__file__)\n"
            "print(config_dir())\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(prefix),
                         cwd="/", timeout=60)
    assert res.returncode == 0, res.stderr
    pkg_prefix, share, module, config = res.stdout.split()
    assert Path(pkg_prefix) == prefix
    assert Path(share) == prefix / "share/parachute_ros"
    assert Path(module).is_relative_to(prefix)  # the installed copy, not the source tree
    assert Path(config) == prefix / "share/parachute_ros/config"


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
