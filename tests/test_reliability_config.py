"""Configuration and files: every parameter validated at start and at runtime, unknown names and
missing required fields named; bad bags and outputs give a clear error, exit 1, and lose nothing.

Parameters: for every parameter of both nodes (each declared spec, the stability node's
``set.*`` ones included) out-of-range and wrong-type values are refused at start (ParameterError:
``parameter 'X': got V; allowed: ...``) and at runtime (the node's validator gives the same text;
``SetParameters`` through rclpy refuses too). Nodes are created in this process (the test domain,
no traffic). Bags and outputs: the CLI in-process (``parachute_ros.cli.main.main``), complementing
tests/test_bag_errors.py (reader-level errors, ``play`` on a missing bag/topic, ``import-csv``
refusing an existing output) with ``estimate``, ``record``, ``make-bag`` and ``play`` cases.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from nodes_harness import use_test_domain

from parachute_ros.bag.messages import FLUID_PRESSURE, IMU, fluid_pressure_message, serialize
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.bag.writer import BagWriter
from parachute_ros.cli.main import main as cli_main
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import load_estimator_config
from parachute_ros.core.model.system import load_system
from parachute_ros.core.paths import config_dir
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.ros.params import ParameterError, Spec


@pytest.fixture(scope="module")
def ctx() -> Iterator[Any]:
    import rclpy

    use_test_domain()
    context = rclpy.Context()
    rclpy.init(context=context, args=[])
    yield context
    rclpy.shutdown(context=context)


def _estimator_node(ctx: Any, **overrides: Any) -> Any:
    from rclpy.parameter import Parameter

    from parachute_ros.ros.descent_estimator import DescentEstimatorNode

    return DescentEstimatorNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def _stability_node(ctx: Any, **overrides: Any) -> Any:
    from rclpy.parameter import Parameter

    from parachute_ros.ros.stability_margins import StabilityMarginsNode

    return StabilityMarginsNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def bad_values(spec: Spec) -> list[Any]:
    """Values ``spec`` must refuse: outside its range or choices, non-finite, of the wrong type."""
    kind, c = spec.kind, spec.constraint
    if kind == "bool":
        return ["yes"]
    if kind == "str":
        return (["no-such-choice"] if c else []) + [1.5]
    if kind in ("float_list", "str_list"):
        return ["not a list"]
    out: list[Any] = []
    assert c is not None and len(c) == 2, spec.name  # every number has a range
    lo, hi = float(c[0]), float(c[1])
    if kind == "float":
        out += [lo - max(1.0, abs(lo)), math.nan, math.inf]
        if hi < 1e300:
            out.append(hi + max(1.0, abs(hi)))
    else:
        out += [int(lo) - 1, 1.5]
        if hi < 2**62:
            out.append(int(hi) + 1)
    return out


def _expected(spec: Spec, value: Any) -> str:
    return f"parameter {spec.name!r}: got {value!r}"


def _cases(specs: list[Spec]) -> list[tuple[Spec, Any]]:
    return [(s, v) for s in specs for v in bad_values(s)]


def test_every_estimator_parameter_is_refused_out_of_range_at_start_and_at_runtime(ctx: Any) -> None:
    from rclpy.parameter import Parameter

    from parachute_ros.ros.estimator_params import ALL_SPECS

    cases = _cases(list(ALL_SPECS))
    assert len(cases) > 2 * len(ALL_SPECS) - 10
    node = _estimator_node(ctx)
    try:
        for spec, value in cases:
            with pytest.raises(ParameterError) as err:
                _estimator_node(ctx, **{spec.name: value})
            msg = str(err.value)
            assert msg.startswith(_expected(spec, value)) and f"allowed: {spec.describe_allowed()}" in msg, msg
            # runtime: the node's own validator, then the full rclpy path (as `ros2 param set`)
            res = node._guard._on_set([Parameter(spec.name, value=value)])
            assert not res.successful and res.reason == f"{_expected(spec, value)}; allowed: " \
                f"{spec.describe_allowed()}", (spec.name, value, res.reason)
            res = node.set_parameters([Parameter(spec.name, value=value)])[0]
            assert not res.successful and res.reason, (spec.name, value)
        assert node._guard.refused >= len(cases)
        # the values in force are unchanged
        assert node.get_parameter("node.max_backlog_s").value == 1.0
    finally:
        node.destroy_node()


def test_every_stability_parameter_is_refused_out_of_range_at_start_and_at_runtime(ctx: Any) -> None:
    from rclpy.parameter import Parameter

    node = _stability_node(ctx)
    try:
        cases = [(s, v) for s, v in _cases(list(node.specs)) if not (s.read_only and s.kind.endswith("list"))]
        assert any(s.name.startswith("set.") for s, _ in cases)
        for spec, value in cases:
            with pytest.raises(ParameterError) as err:
                _stability_node(ctx, **{spec.name: value})
            assert str(err.value).startswith(_expected(spec, value)), (spec.name, str(err.value))
            res = node._guard._on_set([Parameter(spec.name, value=value)])
            assert not res.successful and res.reason.startswith(_expected(spec, value)), (spec.name, res.reason)
            assert not node.set_parameters([Parameter(spec.name, value=value)])[0].successful
    finally:
        node.destroy_node()


def test_read_only_unknown_and_cross_checked_parameters(ctx: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from rclpy.exceptions import ParameterNotDeclaredException
    from rclpy.parameter import Parameter

    node = _estimator_node(ctx)
    try:
        res = node.set_parameters([Parameter("system", value="hemispherical")])[0]
        assert not res.successful and "read-only" in res.reason
        with pytest.raises(ParameterNotDeclaredException):
            node.set_parameters([Parameter("node.max_backlog", value=1.0)])
        res = node._guard._on_set([Parameter("limits.min_pressure_pa", value=120000.0)])
        assert not res.successful and "parameter 'limits.min_pressure_pa': got 120000.0" in res.reason
    finally:
        node.destroy_node()
    # a parameter the node does not have (a shared /** file, a typo) is warned about by name, with
    # the closest known one, and not declared; the node starts (ROS users' habit, issue 21)
    import parachute_ros.ros.params as params

    warnings: list[str] = []

    class _Log:
        def warning(self, text: str, **_: Any) -> None:
            warnings.append(text)

    monkeypatch.setattr(params, "log", lambda _node: _Log())
    node = _estimator_node(ctx, **{"node.max_backlog": 1.0})
    try:
        assert not node.has_parameter("node.max_backlog")
    finally:
        node.destroy_node()
    node = _stability_node(ctx, rate=2.0)
    node.destroy_node()
    assert any("parameter(s) node 'descent_estimator' does not have: 'node.max_backlog' "
               "(did you mean 'node.max_backlog_s'?)" in w for w in warnings), warnings
    assert any("parameter(s) node 'stability_margins' does not have: 'rate'" in w for w in warnings), warnings
    with pytest.raises(ConfigError, match=r"process_noise\.qq"):
        load_estimator_config({"process_noise.qq": 0.1})


def test_missing_required_system_fields_are_named(ctx: Any, tmp_path: Path) -> None:
    raw = yaml.safe_load((config_dir() / "systems" / "default.yaml").read_text())
    del raw["store"]["mass_kg"]
    broken = tmp_path / "broken.yaml"
    broken.write_text(yaml.safe_dump(raw))
    with pytest.raises(ParameterError, match=r"store\.mass_kg: required field is missing"):
        _estimator_node(ctx, system=str(broken))
    with pytest.raises(ParameterError, match=r"store\.mass_kg: required field is missing"):
        _stability_node(ctx, system=str(broken))
    with pytest.raises(ParameterError, match=r"no-such-system"):
        _estimator_node(ctx, system="no-such-system")


# ---- bags and outputs ------------------------------------------------------------------------
def run_cli(*args: str) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = cli_main(list(args))
    return code, err.getvalue()


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "drop"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=3.0, imu_rate_hz=50.0, truth_rate_hz=50.0))
    return path


def _estimate(bag: Path, out: Path, *extra: str) -> tuple[int, str]:
    pytest.importorskip("parachute_ros.cli.estimate")
    return run_cli("estimate", str(bag), "--out", str(out), "--no-plots", "--no-mcap", *extra)


def test_existing_outputs_are_refused_without_force_and_left_untouched(bag: Path, tmp_path: Path) -> None:
    before = _digest(bag)
    for args in (("make-bag", "--out", str(bag), "--duration", "1"),
                 ("record", "--out", str(bag), "--topics", "/imu/data", "--duration", "1")):
        code, err = run_cli(*args)
        assert code == 1, err
        assert f"output bag {str(bag)!r} already exists; pass --force to overwrite it" in err
    assert _digest(bag) == before
    out = tmp_path / "est"
    code, err = _estimate(bag, out)
    assert code == 0, err
    first = _digest(out)
    code, err = _estimate(bag, out)
    assert code == 1 and "already exists; pass --force to overwrite it" in err
    assert _digest(out) == first
    # --force never deletes a directory that is not a bag
    precious = tmp_path / "thesis"
    precious.mkdir()
    (precious / "chapter1.tex").write_text("x")
    code, err = run_cli("record", "--out", str(precious), "--topics", "/imu/data", "--duration", "1", "--force")
    assert code == 1 and "is a non-empty directory that is not a bag" in err
    assert (precious / "chapter1.tex").read_text() == "x"


def test_outputs_that_cannot_be_created_are_clear_errors(bag: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, err = run_cli("record", "--out", str(blocker / "bag"), "--topics", "/imu/data", "--duration", "1")
    assert code == 1 and f"cannot create {str(blocker)!r}" in err
    code, err = _estimate(bag, blocker / "out")
    assert code == 1 and f"cannot create {str(blocker / 'out')!r}" in err
    assert blocker.read_text() == "x"


def _damaged(bag: Path, tmp_path: Path, how: str) -> Path:
    copy = tmp_path / how
    shutil.copytree(bag, copy)
    data = next(p for p in copy.iterdir() if p.suffix == ".mcap")
    if how == "truncated":
        raw = data.read_bytes()
        data.write_bytes(raw[: len(raw) // 3])
    elif how == "unreadable":  # the storage file is a directory (as root, permissions would not stop us)
        data.unlink()
        data.mkdir()
    elif how == "no_storage_file":
        data.unlink()
    return copy


@pytest.mark.parametrize("how", ["truncated", "unreadable", "no_storage_file"])
def test_damaged_bags_are_clear_errors_for_play_and_estimate(bag: Path, tmp_path: Path, how: str) -> None:
    damaged = _damaged(bag, tmp_path, how)
    before = _digest(damaged)
    code, err = run_cli("play", str(damaged), "--wait-for-subscribers", "0", "--quiet")
    assert code == 1 and err.startswith(f"parachute-ros play: error: bag {str(damaged)!r}: "), err
    assert "Traceback" not in err
    code, err = _estimate(damaged, tmp_path / f"out_{how}")
    assert code == 1 and err.startswith(f"parachute-ros estimate: error: bag {str(damaged)!r}: "), err
    assert _digest(damaged) == before and not (tmp_path / f"out_{how}" / "estimates.csv").exists()


def test_empty_bag_missing_topic_and_wrong_type_for_estimate(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    with BagWriter(empty) as w:
        w.add_topic("/imu/data", IMU)
    code, err = _estimate(empty, tmp_path / "o1")
    assert code == 1 and "contains no messages" in err
    code, err = run_cli("play", str(empty), "--wait-for-subscribers", "0", "--quiet")
    assert code == 1 and "contains no messages" in err, err
    wrong = tmp_path / "wrong"
    with BagWriter(wrong) as w:  # a barometer message type on the IMU topic
        w.add_topic("/imu/data", FLUID_PRESSURE)
        w.add_topic("/baro", FLUID_PRESSURE)
        for k in range(1, 20):
            w.write("/imu/data", k * 10**8, serialize(fluid_pressure_message(k * 10**8, "imu_link", 90000.0)))
            w.write("/baro", k * 10**8, serialize(fluid_pressure_message(k * 10**8, "baro_link", 90000.0)))
    code, err = _estimate(wrong, tmp_path / "o2")
    assert code == 1 and "topic '/imu/data' has type 'sensor_msgs/msg/FluidPressure', expected " \
                         "'sensor_msgs/msg/Imu'" in err, err
    other = tmp_path / "other_topic"
    with BagWriter(other) as w:  # pressure, but not on the topics the estimator reads
        w.add_topic("/pressure", FLUID_PRESSURE)
        for k in range(1, 20):
            w.write("/pressure", k * 10**8, serialize(fluid_pressure_message(k * 10**8, "baro_link", 90000.0)))
    code, err = _estimate(other, tmp_path / "o3")
    assert code == 1 and "no topic '/imu/data'; topics in the bag: ['/pressure']" in err, err


def test_a_bag_cannot_make_the_player_import_a_module(tmp_path: Path) -> None:
    """The type name of a bag's topic is checked before anything is imported: 'this/msg/X' would
    import (and run) Python's ``this`` module."""
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg("int32 a", "this/msg/X"))
    path = tmp_path / "zen"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/zen", "this/msg/X", typestore=ts)
        w.write(c, 10**9, ts.serialize_cdr(ts.types["this/msg/X"](a=1), "this/msg/X"))
    sys.modules.pop("this", None)
    code, err = run_cli("play", str(path), "--wait-for-subscribers", "0", "--quiet")
    assert code == 1 and "message type 'this/msg/X' is not available" in err, err
    assert "this" not in sys.modules


def test_malformed_bag_metadata_is_a_clear_error(bag: Path, tmp_path: Path) -> None:
    odd = tmp_path / "odd"
    shutil.copytree(bag, odd)
    meta = odd / "metadata.yaml"
    text = meta.read_text()
    assert "parachute_ros.epoch_ns: '" in text
    meta.write_text(text.replace("parachute_ros.epoch_ns: '", "parachute_ros.epoch_ns: 'x"))
    code, err = _estimate(odd, tmp_path / "out")
    assert code == 1 and "metadata custom_data 'parachute_ros.epoch_ns' is 'x" in err and "Traceback" not in err
