"""Node parameters over DDS: YAML loading, refusal at start and at runtime, changes taking effect."""

from __future__ import annotations

import contextlib
import itertools
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from nodes_harness import (
    CONFIG,
    Listener,
    NodeProcess,
    estimator,
    play,
    stability,
    stability_cli_json,
    stamp_ns,
    statuses,
)
from parachute_ros_interfaces.msg import DescentEstimate
from rcl_interfaces.srv import DescribeParameters
from ros_helpers import REPO, ros_env
from std_msgs.msg import String

from parachute_ros.bag import messages
from parachute_ros.bag.reader import _decode, read_raw
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _run_to_exit(module: str, *ros_args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", module, "--ros-args", *ros_args], capture_output=True, text=True,
                          timeout=60, env=ros_env(), cwd=REPO)


@pytest.fixture()
def listener() -> Any:
    lis = Listener()
    yield lis
    lis.close()


def test_bad_values_are_refused_at_start_with_a_reason(tmp_path: Path) -> None:
    est = "parachute_ros.ros.descent_estimator"
    res = _run_to_exit(est, "-p", "process_noise.altitude:=-1.0")
    assert res.returncode == 2
    assert "descent_estimator: error: parameter 'process_noise.altitude': got -1.0; allowed: a number in [0, 100]" \
        in res.stderr
    res = _run_to_exit(est, "-p", "mode:=fast")
    assert res.returncode == 2
    assert "parameter 'mode': got 'fast'; allowed: one of ['imu_baro', 'baro_only', 'imu_only']" in res.stderr
    res = _run_to_exit(est, "-p", "node.output_rate_hz:=fast")
    assert res.returncode == 2 and "parameter 'node.output_rate_hz': got 'fast' (a str was given)" in res.stderr
    res = _run_to_exit("parachute_ros.ros.stability_margins", "-p", "set.store.mass_kg:=0.0")
    assert res.returncode == 2 and "store.mass_kg: must be > 0, got 0.0" in res.stderr
    shared = tmp_path / "shared.yaml"  # a value out of range in a shared file is refused all the same
    shared.write_text("/**:\n  ros__parameters:\n    node:\n      marker_rate_hz: -1.0\n")
    res = _run_to_exit(est, "--params-file", str(shared))
    assert res.returncode == 2
    assert "parameter 'node.marker_rate_hz': got -1.0; allowed: a number in [0, 1000]" in res.stderr


SHARED = """\
/**:
  ros__parameters:
    robot_description: "<robot/>"   # for other nodes of the system
    publish_frequency: 30
    empty_list: []
    process_noise:
      altitudee: 0.1                 # a typo
    node:
      marker_rate_hz: 4.0            # known: applied
"""


@pytest.mark.parametrize("module", ["parachute_ros.ros.descent_estimator", "parachute_ros.ros.stability_margins"])
def test_a_shared_params_file_with_unrelated_parameters_starts_the_node(tmp_path: Path, listener: Listener,
                                                                        module: str) -> None:
    """A ``/**`` section (the ROS norm for shared files) with parameters of other nodes: warned about
    by name, with the closest known name for a typo; the node starts and applies the ones it has."""
    shared = tmp_path / "shared.yaml"
    shared.write_text(SHARED)
    name = module.rsplit(".", 1)[1]
    node = NodeProcess(module, ["--params-file", str(shared)], tmp_path / "node.log")
    try:
        node.wait_for_line("system 'default'", 60.0)
        text = node.text()
        assert "[WARN]" in text and "ignoring " in text and f"parameter(s) node {name!r} does not have: " in text
        for unknown in ("'empty_list'", "'publish_frequency'", "'robot_description'"):
            assert unknown in text
        if name == "descent_estimator":
            assert "'process_noise.altitudee' (did you mean 'process_noise.altitude'?)" in text
            assert "'node.marker_rate_hz'" not in text
            assert lis_value(listener, name, "node.marker_rate_hz") == 4.0
        else:
            assert "'node.marker_rate_hz'" in text
    finally:
        assert node.stop() == 0, node.text()


def lis_value(lis: Listener, node: str, name: str) -> Any:
    return lis.get_parameters(node, [name])[name]


def test_yaml_loads_and_runtime_changes_are_validated_and_take_effect(tmp_path: Path, listener: Listener) -> None:
    cfg = EstimatorConfig.defaults().with_updates({"process_noise.altitude": 0.25, "gating.probability": 0.999})
    path = tmp_path / "estimator.yaml"
    path.write_text(yaml.safe_dump(cfg.as_ros_parameters()))
    lis = listener
    lis.subscribe("/estimate/odometry", Odometry)
    lis.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", estimator_yaml=path)
    try:
        got = lis.get_parameters("descent_estimator", ["process_noise.altitude", "gating.probability", "mode",
                                                       "node.world_frame", "use_sim_time"])
        assert got == {"process_noise.altitude": 0.25, "gating.probability": 0.999, "mode": "imu_baro",
                       "node.world_frame": "odom", "use_sim_time": True}
        desc = lis.call(DescribeParameters, "/descent_estimator/describe_parameters",
                        DescribeParameters.Request(names=["process_noise.altitude", "mode", "health.nis_window"]))
        q, mode, window = desc.descriptors
        assert q.description.startswith("altitude rate noise")
        assert (q.floating_point_range[0].from_value, q.floating_point_range[0].to_value) == (0.0, 100.0)
        assert mode.additional_constraints == "one of: imu_baro, baro_only, imu_only"
        assert window.integer_range[0].from_value == 1
        # refused at runtime, with the reason
        res = lis.set_parameters("descent_estimator", {"process_noise.altitude": 250.0})  # descriptor range
        assert not res[0].successful
        assert res[0].reason == "Parameter process_noise.altitude out of range Min: 0.0, Max: 100.0, value: 250.0"
        res = lis.set_parameters("descent_estimator", {"limits.min_pressure_pa": 120000.0})  # the core's check
        assert not res[0].successful
        assert res[0].reason == ("parameter 'limits.min_pressure_pa': got 120000.0; allowed: less than "
                                 "limits.max_pressure_pa = 113000.0")
        res = lis.set_parameters("descent_estimator", {"system": "cruciform_4to1"})
        assert not res[0].successful and res[0].reason == "Trying to set a read-only parameter: system."
        assert lis.get_parameters("descent_estimator", ["process_noise.altitude"]) == {"process_noise.altitude": 0.25}
        # accepted: baro only, every 0.2 s of measurement time
        res = lis.set_parameters("descent_estimator", {"mode": "baro_only", "node.output_rate_hz": 5.0})
        assert all(r.successful for r in res), [r.reason for r in res]
        bag = tmp_path / "bag"
        make_drop_bag(load_system("default"), load_sensor_profile("consumer"), bag,
                      DropBagOptions(duration_s=6.0, imu_rate_hz=100.0, baro_rate_hz=25.0, truth_rate_hz=50.0))
        lis.wait_for_publishers(["/estimate/odometry"])
        play(bag, "--rate", "2")
        lis.wait_for(lambda: len(lis.get("/estimate/odometry")) >= 25, 20.0, "estimates")
        raw = read_raw(bag, {"/baro": messages.FLUID_PRESSURE})
        baro_ns = set(_decode(raw["/baro"][1], messages.FLUID_PRESSURE)[0].tolist())
        stamps = [stamp_ns(m) for m in lis.get("/estimate/odometry")]
        assert set(stamps) <= baro_ns  # baro_only: estimates only at barometer samples
        assert min(b - a for a, b in itertools.pairwise(stamps)) >= 0.2e9 - 1e6  # at most 5 Hz
        lis.wait_for(lambda: any("sample_rejected.imu.mode" in s["values"]
                                 for s in statuses(lis.get("/diagnostics"), "descent_estimator: Filter")), 5.0,
                     "IMU samples counted as rejected by the mode")
        final = statuses(lis.get("/diagnostics"), "descent_estimator: Filter")[-1]["values"]
        assert final["reset_reasons.parameters_changed"] == "1"
        assert final["mode"] == "baro_only"
    finally:
        assert node.stop() == 0, node.text()


def test_stability_parameters_change_at_runtime(tmp_path: Path, listener: Listener) -> None:
    lis = listener
    lis.subscribe("/stability/report", String)
    node = stability(tmp_path / "stability.log", "-p", "rate_hz:=5.0")
    try:
        pub = lis.node.create_publisher(DescentEstimate, "/estimate", 10)
        lis.wait_for(lambda: pub.get_subscription_count() > 0, 10.0, "stability_margins subscribing")

        def send(h: float, sec: int) -> None:
            msg = DescentEstimate()
            msg.header.stamp.sec, msg.header.frame_id = sec, "odom"
            msg.altitude = h
            pub.publish(msg)

        # the first report may go out before DDS has matched this listener with the node's report
        # publisher (volatile: it is not repeated), so estimates with new stamps are sent until one arrives
        for sec in range(100, 120):
            send(812.5, sec)
            with contextlib.suppress(TimeoutError):
                lis.wait_for(lambda: len(lis.get("/stability/report")) >= 1, 0.5, "a stability report")
                break
        lis.wait_for(lambda: len(lis.get("/stability/report")) >= 1, 1.0, "a stability report")
        first = json.loads(lis.get("/stability/report")[-1].data)
        assert first == stability_cli_json(812.5)
        res = lis.set_parameters("stability_margins", {"set.store.mass_kg": 0.0})
        assert not res[0].successful and "store.mass_kg: must be > 0, got 0.0" in res[0].reason
        res = lis.set_parameters("stability_margins", {"set.store.mass_kg": 80.0})
        assert res[0].successful, res[0].reason
        send(812.5, 200)
        lis.wait_for(lambda: json.loads(lis.get("/stability/report")[-1].data)["derived"]["m"] != first["derived"]["m"],
                     10.0, "a report for the heavier store")
        assert json.loads(lis.get("/stability/report")[-1].data) == stability_cli_json(
            812.5, "--set", "store.mass_kg=80")
        assert lis.get_parameters("stability_margins", ["system", "set.store.mass_kg", "set.lines.length_m"]) == {
            "system": "default", "set.store.mass_kg": 80.0, "set.lines.length_m": 6.0}
        assert (CONFIG / "stability.yaml").is_file()
    finally:
        assert node.stop() == 0, node.text()
