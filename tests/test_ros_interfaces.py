"""The typed interfaces without DDS: DescentEstimate / StabilityMargins from the core's results,
their CDR round trip through rosbags (the typestore registered from the .msg text), the
markers' geometry, and the shipped .msg files against the documentation."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message

from parachute_ros.bag import messages
from parachute_ros.core.estimation.outputs import make_estimate
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model.system import load_system
from parachute_ros.core.stability.margins import analyze
from parachute_ros.ros.conversions import time_msg
from parachute_ros.ros.estimate_message import NOT_ESTIMATED, FilterState, descent_estimate, is_finite
from parachute_ros.ros.margins_message import stability_margins
from parachute_ros.ros.markers import CANOPY, LINES, STORE, VELOCITY, MarkerSet

REPO = Path(__file__).resolve().parents[1]
pytest.importorskip("parachute_ros_interfaces.msg", reason="tools/build_interfaces.py has not been run")
from parachute_ros_interfaces.msg import DescentEstimate  # noqa: E402


def _filter_step() -> tuple[object, StateLayout, np.ndarray, np.ndarray]:
    layout = StateLayout.build(imu=False, baro=True, drag_scale=False, lag=False)
    x = np.array([900.0, -0.2, 0.5, 7.0, 0.1, 12.0])
    P = np.diag([4.0, 0.01, 0.25, 0.36, 0.0004, 9.0])
    P[0, 1] = P[1, 0] = 0.05
    P[1, 4] = P[4, 1] = -0.001  # a theta-q cross term (dropped by Odometry's block layout)
    est = make_estimate(12.5, x, P, layout, 0.3, nis={"baro": 0.7}, accepted=True, source="baro")
    return est, layout, x, P


def _estimate_message() -> tuple[DescentEstimate, object, StateLayout, np.ndarray]:
    est, layout, x, P = _filter_step()
    msg = descent_estimate(est, time_msg(12_500_000_000), world_frame="odom", child_frame="base_link",
                           system_name="default", mode="baro_only",
                           state=FilterState(layout.names, x, P), resets=3)
    return msg, est, layout, P


def test_descent_estimate_carries_the_estimate_and_the_full_covariance() -> None:
    msg, est, layout, P = _estimate_message()
    assert (msg.header.frame_id, msg.child_frame_id, msg.system_name) == ("odom", "base_link", "default")
    assert (msg.altitude, msg.pitch, msg.u, msg.w, msg.pitch_rate) == (900.0, -0.2, 0.5, 7.0, 0.1)
    assert msg.altitude_sigma == 2.0 and msg.pitch_sigma == pytest.approx(0.1)
    assert (msg.speed, msg.descent_rate, msg.angle_of_attack) == (est.speed, est.descent_rate, est.alpha)
    assert msg.descent_rate_sigma == est.descent_rate_std and msg.angle_of_attack_sigma == est.alpha_std
    assert list(msg.state_names) == list(layout.names) and list(msg.state)[5] == 12.0
    cov = np.array(msg.covariance).reshape(len(layout.names), -1)
    assert np.array_equal(cov, P) and cov[1, 4] == -0.001
    assert (msg.mode, msg.source, msg.accepted, msg.resets) == ("baro_only", "baro", True, 3)
    assert list(msg.nis_sensors) == ["baro"] and list(msg.nis) == [0.7]
    assert is_finite(msg)


def test_the_planar_filter_fills_the_3d_fields_as_documented() -> None:
    msg, est, _, _ = _estimate_message()
    assert msg.model == DescentEstimate.MODEL_PITCH_PLANE
    assert (msg.tilt, msg.tilt_sigma) == (0.2, msg.pitch_sigma)
    assert (msg.tilt_azimuth, msg.tilt_azimuth_sigma) == (math.pi, NOT_ESTIMATED)  # pitch < 0: towards -x
    assert (msg.total_angle_of_attack, msg.total_angle_of_attack_sigma) == (abs(est.alpha), est.alpha_std)
    assert (msg.horizontal_air_speed, msg.horizontal_air_speed_sigma) == (abs(est.lateral_velocity),
                                                                          est.lateral_velocity_std)
    for value, sigma in ((msg.v, msg.v_sigma), (msg.spin_rate, msg.spin_rate_sigma),
                         (msg.wind.x, msg.wind_sigma.x), (msg.wind.z, msg.wind_sigma.z)):
        assert (value, sigma) == (0.0, NOT_ESTIMATED)


def test_a_non_finite_state_is_detected() -> None:
    msg, *_ = _estimate_message()
    msg.covariance[7] = math.inf
    assert not is_finite(msg)


def test_a_state_that_does_not_match_its_names_is_refused() -> None:
    est, layout, x, P = _filter_step()
    with pytest.raises(ValueError, match="state of 5 and covariance of 36 values for 6 state names"):
        descent_estimate(est, messages.stamp(1), world_frame="odom", child_frame="base_link", system_name="s",
                         mode="baro_only", state=FilterState(layout.names, x[:5], P), resets=0)


def _to_rosbags(msg: object) -> object:
    """The rosbags typestore's message with the fields of an rclpy message (nested by name)."""
    types = messages.typestore().types
    name = msg.__class__.__module__.split(".")[0] + "/msg/" + msg.__class__.__name__
    cls = types[name]
    kwargs = {}
    for field, kind in msg.get_fields_and_field_types().items():
        value = getattr(msg, field)
        if "/" in kind and not kind.startswith("sequence"):
            kwargs[field] = _to_rosbags(value)
        elif kind.startswith("sequence<double"):
            kwargs[field] = np.asarray(value, dtype=np.float64)
        elif kind.startswith("sequence<string"):
            kwargs[field] = list(value)
        else:
            kwargs[field] = value
    return cls(**kwargs)


@pytest.mark.parametrize("which", ["estimate", "margins"])
def test_the_registered_definitions_match_rosidl_field_by_field(which: str) -> None:
    """Bytes of the typestore registered from the .msg text decode in rclpy to the same message
    (rclpy's own serializer pads its buffer to an upper bound, which the wire and rosbag2 do
    not: bags are read from the wire bytes in the node tests)."""
    if which == "estimate":
        msg, *_ = _estimate_message()
        msg.nis_sensors, msg.nis = [], []  # an init estimate: an empty sequence
    else:
        j = analyze(load_system("default"), altitude_m=300.0).to_json_dict()
        msg = stability_margins(j, time_msg(5), "odom", ground_level=False)
    data = messages.serialize(_to_rosbags(msg))
    back = deserialize_message(data, type(msg))
    assert back == msg
    again = messages.deserialize(data, messages.DESCENT_ESTIMATE if which == "estimate" else messages.STABILITY_MARGINS)
    assert messages.serialize(again) == data


def test_stability_margins_come_from_the_cli_json() -> None:
    j = analyze(load_system("cruciform_4to1"), altitude_m=500.0).to_json_dict()
    m = stability_margins(j, messages.stamp(5), "odom", ground_level=False)
    assert list(m.roots_real) == [z[0] for z in j["eigenvalues"]]
    assert list(m.roots_imag) == [z[1] for z in j["eigenvalues"]]
    assert (m.altitude, m.air_density, m.trim_speed) == (500.0, j["derived"]["rho"], j["equilibrium"]["V0"])
    assert m.largest_real_part == max(z[0] for z in j["eigenvalues"])
    assert m.unstable_roots == sum(z[0] > 0 for z in j["eigenvalues"]) and m.stable == j["stable"]
    assert list(m.routh_hurwitz_names) == list(j["routh_hurwitz"]["margins"])
    assert m.routh_hurwitz_stable == j["routh_hurwitz"]["stable"]
    assert m.cn_alpha == j["derived"]["CN_alpha"] and m.spin_rate == 0.0
    assert (m.system_name, m.ground_level, m.cn_alpha_sigma) == ("cruciform_4to1", False, NOT_ESTIMATED)


def test_the_default_system_margins_flag_its_oscillatory_mode_and_critical_slope() -> None:
    j = analyze(load_system("default"), altitude_m=0.0).to_json_dict()
    m = stability_margins(j, messages.stamp(5), "odom", ground_level=True)
    assert m.has_oscillatory_mode and (m.damping_ratio, m.period) == (j["damping_ratio"], j["period_s"])
    assert m.has_critical_cn_alpha and m.critical_cn_alpha == j["critical_CN_alpha"]
    assert m.cn_alpha_margin == pytest.approx(j["derived"]["CN_alpha"] - j["critical_CN_alpha"])
    j["critical_CN_alpha"], j["damping_ratio"] = None, None  # no stabilising slope, no pair
    m = stability_margins(j, messages.stamp(5), "odom", ground_level=True)
    assert not m.has_critical_cn_alpha and (m.critical_cn_alpha, m.cn_alpha_margin) == (0.0, 0.0)
    assert not m.has_oscillatory_mode and m.damping_ratio == 0.0


def test_markers_place_canopy_lines_and_store_along_the_axis() -> None:
    system = load_system("default")
    arr = MarkerSet(system).array(messages.stamp(1), "base_link", u=0.5, w=7.0)
    by_id = {m.id: m for m in arr.markers}
    assert sorted(by_id) == [CANOPY, LINES, STORE, VELOCITY]
    assert all(m.header.frame_id == "base_link" and m.frame_locked for m in arr.markers)
    # child frame z = -body z: the canopy above the origin, the store below it at z_store
    assert by_id[STORE].pose.position.z == pytest.approx(-system.z_store)
    assert by_id[CANOPY].pose.position.z > 0.0 > by_id[STORE].pose.position.z
    assert by_id[CANOPY].scale.x == system.canopy.diameter_m
    pts = by_id[LINES].points
    assert len(pts) == 16
    for skirt, apex in zip(pts[::2], pts[1::2], strict=True):  # each line as long as the rigging
        length = math.dist((skirt.x, skirt.y, skirt.z), (apex.x, apex.y, apex.z))
        assert length == pytest.approx(system.line_length_m)
    tip = by_id[VELOCITY].points[1]
    assert (tip.x, tip.y, tip.z) == (0.5, 0.0, -7.0)  # (u, 0, -w) in FLU


def _fields(msg_text: str) -> list[str]:
    out = []
    for line in msg_text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and "=" not in line:
            out.append(line.split()[1])
    return out


@pytest.mark.parametrize("name", ["DescentEstimate", "StabilityMargins"])
def test_every_field_is_documented_in_topics_md(name: str) -> None:
    text = (REPO / "parachute_ros_interfaces" / "msg" / f"{name}.msg").read_text()
    doc = (REPO / "msg_docs" / "topics.md").read_text()
    section = doc[doc.index(f"### `{name}`"):]
    section = section[:section.index("\n## ", 1)] if "\n## " in section[1:] else section
    missing = [f for f in _fields(text) if not re.search(rf"`{re.escape(f)}`", section)]
    assert not missing, f"{name} fields not in msg_docs/topics.md: {missing}"


def test_the_typestore_registers_the_installed_definitions() -> None:
    share = messages.interface_share()
    assert share is not None
    src = REPO / "parachute_ros_interfaces" / "msg"
    for path in src.glob("*.msg"):
        assert (share / "msg" / path.name).read_text() == path.read_text(), f"{path.name}: rebuild the interfaces"
    assert {messages.DESCENT_ESTIMATE, messages.STABILITY_MARGINS} <= set(messages.typestore().types)
