"""Estimator configuration: the ROS parameter layout, validation messages, parameter specs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import EstimatorConfig, load_estimator_config
from parachute_ros.core.estimation.params import SPECS

CONFIG = Path(__file__).resolve().parents[1] / "config" / "estimator.yaml"
DOCS = [Path(__file__).resolve().parents[1] / "msg_docs" / f for f in ("estimator.md", "estimator_parameters.md")]


def test_shipped_yaml_holds_every_parameter_at_its_default() -> None:
    doc = yaml.safe_load(CONFIG.read_text())
    params = doc["/**/descent_estimator"]["ros__parameters"]  # the key of any namespace
    assert set(params) == {s.name for s in SPECS}
    assert load_estimator_config(CONFIG).values == EstimatorConfig.defaults().values


def test_every_parameter_is_documented_in_msg_docs() -> None:
    text = "".join(d.read_text() for d in DOCS)
    missing = [s.name for s in SPECS if f"`{s.name}`" not in text]
    assert missing == []


def test_layouts_nested_flat_and_wildcard_node_are_equivalent() -> None:
    flat = load_estimator_config({"descent_estimator": {"ros__parameters": {
        "process_noise.altitude": 0.5, "mode": "baro_only"}}})
    nested = load_estimator_config({"/**": {"ros__parameters": {
        "process_noise": {"altitude": 0.5}, "mode": "baro_only"}}})
    bare = load_estimator_config({"process_noise.altitude": 0.5, "mode": "baro_only"})
    assert flat.values == nested.values == bare.values
    assert flat.process_noise.altitude == 0.5 and flat.mode == "baro_only"


def test_yaml_1_1_exponent_strings_are_read_as_numbers(tmp_path: Path) -> None:
    p = tmp_path / "e.yaml"
    p.write_text("descent_estimator:\n  ros__parameters:\n    process_noise.gyro_bias: 1e-4\n")
    assert load_estimator_config(p).process_noise.gyro_bias == pytest.approx(1e-4)


def test_out_of_range_value_names_parameter_value_and_range() -> None:
    with pytest.raises(ConfigError) as err:
        EstimatorConfig.defaults().with_updates({"gating.probability": 1.5})
    assert str(err.value) == ("parameter 'gating.probability': got 1.5; allowed: a number in "
                              "[0.5, 1]")


def test_wrong_choice_and_wrong_type_are_refused() -> None:
    cfg = EstimatorConfig.defaults()
    with pytest.raises(ConfigError, match=re.escape(
            "parameter 'mode': got 'gps'; allowed: one of ['imu_baro', 'baro_only', 'imu_only']")):
        cfg.with_updates({"mode": "gps"})
    with pytest.raises(ConfigError, match=re.escape(
            "parameter 'still.enabled': got 1; allowed: true or false")):
        cfg.with_updates({"still.enabled": 1})
    with pytest.raises(ConfigError, match="allowed: an integer in"):
        cfg.with_updates({"health.nis_window": 10.5})
    with pytest.raises(ConfigError, match="got nan"):
        cfg.with_updates({"baro.noise_std": float("nan")})


def test_unknown_parameter_suggests_the_close_name() -> None:
    with pytest.raises(ConfigError, match=re.escape(
            "unknown estimator parameter 'proces_noise.altitude'; did you mean ['process_noise.altitude',")):
        EstimatorConfig.defaults().with_updates({"proces_noise.altitude": 1.0})


def test_with_updates_returns_a_new_config_and_keeps_the_old() -> None:
    a = EstimatorConfig.defaults()
    b = a.with_updates({"baro.noise_std": 25})
    assert b.baro.noise_std == 25.0 and isinstance(b["baro.noise_std"], float)
    assert a.baro.noise_std == 3.0


def test_parameter_specs_have_ros_declarable_shape() -> None:
    specs = EstimatorConfig.parameter_specs()
    assert len(specs) == len(SPECS) == 48  # msg_docs/estimator_parameters.md; the fixed values are constants
    for name, default, description, constraint in specs:
        assert re.fullmatch(r"[a-z_]+(\.[a-z_0-9]+)*", name)
        assert isinstance(default, bool | int | float | str) and description
        if isinstance(default, str):
            assert default in constraint
        elif not isinstance(default, bool):
            lo, hi = constraint
            assert lo <= default <= hi


def test_ros_parameter_roundtrip(tmp_path: Path) -> None:
    cfg = EstimatorConfig.defaults().with_updates({"mode": "imu_only", "gating.probability": 0.999})
    p = tmp_path / "round.yaml"
    p.write_text(yaml.safe_dump(cfg.as_ros_parameters()))
    assert load_estimator_config(p).values == cfg.values


def test_unreadable_and_misplaced_files_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read estimator configuration"):
        load_estimator_config(tmp_path / "missing.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("ros__parameters: {mode: baro_only}\n")
    with pytest.raises(ConfigError, match="ros__parameters must sit under the node name"):
        load_estimator_config(p)
