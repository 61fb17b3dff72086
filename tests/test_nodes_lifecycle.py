"""The managed (lifecycle) variant of descent_estimator over DDS: states gate the processing."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from nodes_harness import CONFIG, Listener, NodeProcess, statuses
from ros_helpers import cli_popen
from std_srvs.srv import SetBool

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NODE = "/descent_estimator"


def _state(lis: Listener) -> int:
    return int(lis.call(GetState, f"{NODE}/get_state", GetState.Request()).current_state.id)


def _change(lis: Listener, transition: int) -> bool:
    req = ChangeState.Request()
    req.transition.id = transition
    return bool(lis.call(ChangeState, f"{NODE}/change_state", req).success)


def _count(lis: Listener) -> int:
    return len(lis.get("/estimate/odometry"))


def _dropped(lis: Listener) -> float:
    f = statuses(lis.get("/diagnostics"), "descent_estimator: Filter")
    return float(f[-1]["values"].get("node_rejected.imu.disabled", "0")) if f else 0.0


def test_lifecycle_states_gate_the_processing(tmp_path: Path) -> None:
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    bag = tmp_path / "bag"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=16.0, imu_rate_hz=100.0, baro_rate_hz=25.0, truth_rate_hz=50.0))
    lis = Listener()
    lis.subscribe("/estimate/odometry", Odometry)
    lis.subscribe("/diagnostics", DiagnosticArray)
    node = NodeProcess("parachute_ros.ros.managed_estimator",
                       ["--params-file", str(cfg), "--params-file", str(CONFIG / "estimator_node.yaml"),
                        "-p", "use_sim_time:=true"], tmp_path / "node.log")
    player = None
    try:
        node.wait_for_line("outputs under", 60.0)
        assert _state(lis) == State.PRIMARY_STATE_UNCONFIGURED
        refused = lis.call(SetBool, f"{NODE}/enable", SetBool.Request(data=True))
        assert not refused.success and "not active" in refused.message
        player = cli_popen("play", str(bag), "--topics", "/imu/data", "/baro", "--wait-for-subscribers", "20",
                           "--quiet")
        lis.wait_for(lambda: _dropped(lis) > 50, 30.0, "IMU samples dropped while unconfigured")
        assert _count(lis) == 0
        assert _change(lis, Transition.TRANSITION_CONFIGURE) and _state(lis) == State.PRIMARY_STATE_INACTIVE
        time.sleep(1.0)
        assert _count(lis) == 0  # inactive: still nothing published
        assert _change(lis, Transition.TRANSITION_ACTIVATE) and _state(lis) == State.PRIMARY_STATE_ACTIVE
        lis.wait_for(lambda: _count(lis) > 100, 30.0, "estimates once active")
        assert _change(lis, Transition.TRANSITION_DEACTIVATE) and _state(lis) == State.PRIMARY_STATE_INACTIVE
        time.sleep(0.5)  # estimates already in flight
        n = _count(lis)
        dropped = _dropped(lis)
        lis.wait_for(lambda: _dropped(lis) > dropped + 50, 15.0, "samples dropped again once inactive")
        assert _count(lis) == n
        assert _change(lis, Transition.TRANSITION_CLEANUP) and _state(lis) == State.PRIMARY_STATE_UNCONFIGURED
        lis.wait_for(lambda: any(s["values"].get("reset_reasons.lifecycle_cleanup") == "1"
                                 for s in statuses(lis.get("/diagnostics"), "descent_estimator: Filter")), 5.0,
                     "the cleanup reset in the diagnostics")
    finally:
        if player is not None:
            player.terminate()
            player.wait(timeout=30)
        code: Any = node.stop()
        lis.close()
    assert code == 0, node.text()
