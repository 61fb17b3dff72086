"""descent_estimator services and clock handling over DDS: reset, enable/disable, looped bag."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from nodes_harness import Listener, estimator, stamp_ns, statuses
from parachute_ros_interfaces.srv import Reset
from ros_helpers import cli_popen
from std_srvs.srv import SetBool

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _bag(path: Path, duration: float) -> Path:
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=duration, imu_rate_hz=100.0, baro_rate_hz=25.0, truth_rate_hz=50.0))
    return path


def _cfg(path: Path) -> Path:
    path.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    return path


def _filter(lis: Listener) -> list[dict[str, Any]]:
    return statuses(lis.get("/diagnostics"), "descent_estimator: Filter")


@pytest.fixture()
def session(tmp_path: Path) -> Any:
    lis = Listener()
    lis.subscribe("/estimate/odometry", Odometry)
    lis.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", estimator_yaml=_cfg(tmp_path / "estimator.yaml"))
    lis.wait_for_publishers(["/estimate/odometry"])
    yield lis, node
    code = node.stop()
    lis.close()
    assert code == 0, node.text()


def _count(lis: Listener) -> int:
    return len(lis.get("/estimate/odometry"))


def test_reset_and_enable_services(session: Any, tmp_path: Path) -> None:
    lis, _node = session
    player = cli_popen("play", str(_bag(tmp_path / "bag", 14.0)), "--topics", "/imu/data", "/baro",
                       "--wait-for-subscribers", "20", "--quiet")
    try:
        lis.wait_for(lambda: _count(lis) > 200, 30.0, "estimates before the reset")
        res = lis.call(Reset, "/descent_estimator/reset", Reset.Request(reason="operator: canopy swap"))
        assert res.success and "re-initialises" in res.message
        n = _count(lis)
        lis.wait_for(lambda: _count(lis) > n + 50, 20.0, "estimates after the reset")
        lis.wait_for(lambda: any(s["values"].get("reset_reasons.service") == "1" for s in _filter(lis)), 5.0,
                     "the reset in the diagnostics")
        warned = next(s for s in _filter(lis) if s["values"].get("reset_reasons.service") == "1")
        assert warned["level"] == 1 and "reset requested on ~/reset: operator: canopy swap" in warned["message"]

        res = lis.call(SetBool, "/descent_estimator/enable", SetBool.Request(data=False))
        assert res.success and res.message == "estimator disabled: samples are counted and dropped"
        time.sleep(0.3)  # estimates already in flight
        n_off = _count(lis)
        time.sleep(1.5)
        assert _count(lis) == n_off  # no output while disabled, although the bag keeps playing
        lis.wait_for(lambda: any(int(s["values"].get("node_rejected.imu.disabled", 0)) > 50 for s in _filter(lis)),
                     5.0, "disabled samples counted")
        assert any("disabled" in s["message"] and s["level"] == 1 for s in _filter(lis))
        res = lis.call(SetBool, "/descent_estimator/enable", SetBool.Request(data=True))
        assert res.success and res.message == "estimator enabled"
        lis.wait_for(lambda: _count(lis) > n_off + 50, 20.0, "estimates after enabling again")
    finally:
        player.send_signal(2)
        player.wait(timeout=20)


def test_looped_bag_resets_the_filter_through_the_clock_jump(session: Any, tmp_path: Path) -> None:
    lis, node = session
    bag = _bag(tmp_path / "bag", 3.0)
    player = cli_popen("play", str(bag), "--topics", "/imu/data", "/baro", "--loop", "--rate", "1.5",
                       "--wait-for-subscribers", "20", "--quiet")
    try:
        def jumps() -> int:
            f = _filter(lis)
            return int(f[-1]["values"]["time jumps"]) if f else 0

        lis.wait_for(lambda: jumps() >= 2, 40.0, "two clock jumps (loops) in the diagnostics")
    finally:
        player.send_signal(2)
        player.wait(timeout=20)
    last = _filter(lis)[-1]
    assert int(last["values"]["reset_reasons.time_jump"]) >= 2
    assert "clock jumped back" in last["values"]["last reset"]
    warned = [s for s in _filter(lis) if "clock jumped back" in s["message"]]
    assert warned and all(s["level"] == 1 for s in warned)
    stamps = [stamp_ns(m) for m in lis.get("/estimate/odometry")]
    backwards = [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]]
    assert len(backwards) >= 2  # estimates resume from the start of the bag after each loop
    after = stamps[backwards[0]:backwards[1]]
    assert len(after) > 100  # the re-initialised filter produced estimates through the second pass
    assert "clock jumped back" in node.text()
