"""The ROS layer's pieces without DDS: conversions, stamp ordering, parameters, diagnostics."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import FluidPressure, Imu

from parachute_ros.bag import messages
from parachute_ros.bag.reader import read_raw, read_samples
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.estimation.outputs import make_estimate
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.intake.ordering import StampMerger
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.ros import conversions as cv
from parachute_ros.ros.diagnostics import ERROR, OK, WARN, Status, TopicMonitor
from parachute_ros.ros.estimator_params import ALL_SPECS, CORE_SPECS
from parachute_ros.ros.estimator_status import HealthTotals
from parachute_ros.ros.params import Spec, check_value, descriptor


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("units") / "bag"
    profile = load_sensor_profile({"name": "with_orientation", "imu": {"preset": "icm42688p", "has_orientation": True,
                                                                       "orientation_noise_rad": 0.01},
                                   "baro": {"preset": "ms5611"}})
    make_drop_bag(load_system("default"), profile, path, DropBagOptions(duration_s=1.0, imu_rate_hz=100.0,
                                                                        baro_rate_hz=25.0, truth_rate_hz=50.0))
    return path


def test_messages_become_exactly_the_samples_of_the_bag_reader(bag: Path) -> None:
    raw = read_raw(bag, {"/imu/data": messages.IMU, "/baro": messages.FLUID_PRESSURE})
    live = [cv.imu_sample(deserialize_message(d, Imu)) for d in raw["/imu/data"][1]]
    live += [cv.baro_sample(deserialize_message(d, FluidPressure)) for d in raw["/baro"][1]]
    offline = read_samples(bag)
    assert sorted(live, key=lambda s: (s.t, type(s).__name__ != "ImuSample")) == offline
    assert all(s.orientation is not None for s in offline if hasattr(s, "orientation"))


def test_refused_messages_name_their_reason() -> None:
    imu = Imu()
    with pytest.raises(cv.MessageRejectedError, match="zero_stamp"):
        cv.imu_sample(imu)
    imu.header.stamp.sec = 5
    imu.linear_acceleration_covariance[0] = -1.0
    with pytest.raises(cv.MessageRejectedError, match="accel_not_provided"):
        cv.imu_sample(imu)
    imu.linear_acceleration_covariance[0] = 0.0
    imu.orientation_covariance[0] = -1.0
    assert cv.imu_sample(imu).orientation is None
    baro = FluidPressure(fluid_pressure=90000.0, variance=-1.0)
    baro.header.stamp.nanosec = 1
    with pytest.raises(cv.MessageRejectedError, match="bad_variance"):
        cv.baro_sample(baro)
    baro.variance = 0.0
    assert cv.baro_sample(baro).variance_pa2 is None and cv.baro_sample(baro).t == 1e-9


def _estimate(theta: float, u: float, w: float, q: float) -> object:
    layout = StateLayout.build(imu=False, baro=True, drag_scale=False, lag=False)
    x = np.array([900.0, theta, u, w, q, 0.0])
    P = np.diag([4.0, 0.01, 0.25, 0.36, 0.0004, 9.0])
    P[0, 1] = P[1, 0] = 0.05  # altitude-theta correlation
    return make_estimate(12.5, x, P, layout, 0.0, nis={}, accepted=True, source="baro")


def test_odometry_follows_rep103_and_maps_the_covariance() -> None:
    e = _estimate(theta=math.radians(10.0), u=0.5, w=7.0, q=0.2)
    msg = cv.odometry(e, cv.time_msg(1_700_000_012_500_000_000), world_frame="world", child_frame="model_origin")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_012, 500_000_000)
    assert (msg.header.frame_id, msg.child_frame_id) == ("world", "model_origin")
    assert msg.pose.pose.position.z == 900.0
    # tilt theta: a rotation by -theta about ENU y (north); the store's up axis leans east
    qo = msg.pose.pose.orientation
    assert (qo.x, qo.z) == (0.0, 0.0) and math.isclose(-2.0 * math.atan2(qo.y, qo.w), math.radians(10.0))
    # descending at theta = 0: the velocity in the (FLU) child frame points down its z axis
    tw = msg.twist.twist
    assert (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.y) == (0.5, 0.0, -7.0, -0.2)
    pc, tc = list(msg.pose.covariance), list(msg.twist.covariance)
    assert (pc[14], pc[28], pc[16], pc[26]) == (4.0, 0.01, -0.05, -0.05)  # z, rot_y, cross terms (sign of -theta)
    assert (tc[0], tc[14], tc[28]) == (0.25, 0.36, 0.0004)
    assert pc[0] == pc[7] == pc[21] == pc[35] == cv.UNOBSERVED_VARIANCE
    tf = cv.transform(msg)  # /tf: the odometry pose, same frames and stamp
    assert (tf.header.frame_id, tf.child_frame_id, tf.header.stamp) == ("world", "model_origin", msg.header.stamp)
    assert (tf.transform.translation.z, tf.transform.rotation.y, tf.transform.rotation.w) == (900.0, qo.y, qo.w)


@given(st.integers(50, 400), st.integers(5, 50), st.floats(0.0, 1.0 / 6.0), st.integers(0, 10**6))
def test_merger_restores_stamp_order_of_any_interleaving(imu_hz: int, baro_hz: int, jitter: float, seed: int) -> None:
    """Regular streams with stamp jitter up to a sixth of their period (the documented assumption)."""
    rng = random.Random(seed)

    def stream(name: str, hz: int, n: int) -> list[tuple[str, float]]:
        p = 1.0 / hz
        return [(name, round(100.0 + i * p + rng.uniform(-jitter, jitter) * p, 6)) for i in range(n)]

    streams = stream("imu", imu_hz, 60), stream("baro", baro_hz, 12)
    arrivals, idx = [], [0, 0]
    while idx[0] < len(streams[0]) or idx[1] < len(streams[1]):  # random interleaving, each stream in order
        k = rng.choice([i for i in (0, 1) if idx[i] < len(streams[i])])
        arrivals.append(streams[k][idx[k]])
        idx[k] += 1
    m = StampMerger(["imu", "baro"], silent_s=1e9, startup_wait_s=1e9)
    out = []
    for i, (name, t) in enumerate(arrivals):
        out += [(t, n) for n, t in m.push(name, t, (name, t), now=float(i) * 1e-3)]
    out += [(t, n) for n, t in m.drain()]
    assert out == sorted(out, key=lambda x: (x[0], x[1] != "imu"))  # stamp order, IMU first on ties
    assert len(out) == len(arrivals) and m.passed_late == 0


def test_merger_holds_only_for_streams_that_can_still_deliver_earlier_samples() -> None:
    m = StampMerger(["imu", "baro"], silent_s=0.25, startup_wait_s=0.5)
    assert m.push("imu", 1.00, "i1", now=0.0) == []  # baro not seen yet: wait (start-up)
    assert m.push("baro", 0.99, "b1", now=0.01) == ["b1"]  # baro's period unknown: i1 waits
    assert m.push("baro", 1.03, "b2", now=0.02) == ["i1"]  # baro's next is >= 1.03 + 0.02
    assert m.push("imu", 1.01, "i2", now=0.03) == ["i2"]
    assert m.push("imu", 1.04, "i3", now=0.04) == ["b2", "i3"]
    assert m.push("imu", 1.06, "i4", now=0.05) == []  # a baro sample at 1.05 could still come
    assert m.flush(now=0.02 + 0.3) == ["i4"]  # baro silent for 0.3 s > 0.25 s: no longer holds
    assert m.push("baro", 1.00, "late", now=0.5) == ["late"] and m.passed_late == 1


def test_every_estimator_parameter_is_declared_with_its_range() -> None:
    core = {s.name: s for s in EstimatorConfig.parameter_specs()}
    assert {s.name for s in CORE_SPECS} == set(core)
    for spec in ALL_SPECS:
        d = descriptor(spec)
        assert d.description
        if spec.kind == "float" and spec.constraint:
            r = d.floating_point_range[0]
            assert (r.from_value, r.to_value) == tuple(float(v) for v in spec.constraint)
        if spec.kind == "str" and spec.constraint:
            read_only = "; read-only: set it at start (params file or -p)" if spec.read_only else ""
            assert d.additional_constraints == "one of: " + ", ".join(spec.constraint) + read_only
    assert len({s.name for s in ALL_SPECS}) == len(ALL_SPECS)


def test_check_value_names_parameter_value_and_range() -> None:
    spec = Spec("node.output_rate_hz", 0.0, "rate", (0.0, 100.0))
    assert check_value(spec, 5) == 5.0
    for bad in (-1.0, math.nan, "x", True):
        with pytest.raises(ConfigError) as err:
            check_value(spec, bad)
        assert str(err.value) == f"parameter 'node.output_rate_hz': got {bad!r}; allowed: a number in [0, 100]"


def test_status_keeps_the_worst_level_and_its_messages() -> None:
    s = Status("x")
    s.report(WARN, "a")
    s.report(OK, "fine")
    assert (s.level, s.message) == (WARN, "a")
    s.report(ERROR, "b")
    s.report(WARN, "c")
    s.report(ERROR, "d")
    assert (s.level, s.message) == (ERROR, "b; d")
    assert s.to_msg().level == bytes([ERROR])


def test_topic_monitor_rate_from_stamps_and_timeout_on_the_wall_clock() -> None:
    mon = TopicMonitor("/imu/data", window_s=5.0)
    for i in range(101):
        mon.tick(1000.0 + 0.01 * i, wall_s=0.005 * i)  # 100 Hz data played at rate 2
    st = mon.status("s", min_hz=50.0, max_hz=200.0, timeout_s=0.5, expected=True, wall_s=0.6)
    assert st.level == OK and math.isclose(float(dict(st.values)["Actual frequency (Hz)"]), 100.0)
    st = mon.status("s", min_hz=50.0, max_hz=200.0, timeout_s=0.5, expected=True, wall_s=1.2)
    assert st.level == ERROR and st.message == "no message on /imu/data for 0.7 s (timeout 0.5 s)"


def test_health_totals_add_retired_filters() -> None:
    h = {"samples": {"imu": 10}, "sample_rejections": {"imu": {"non_finite": 1}},
         "sensors": {"baro": {"accepted": 3, "rejected": {"gated": 2}}}, "reset_reasons": {"time_gap": 1},
         "repairs": 1, "initializations": 1}
    tot = HealthTotals()
    tot.retire(h)
    tot.note_reset("parameters_changed")
    m = tot.merged(h)
    assert m["samples"] == {"imu": 20} and m["sample_rejections"] == {"imu": {"non_finite": 2}}
    assert m["sensors"]["baro"] == {"accepted": 6, "rejected": {"gated": 4}}
    assert m["reset_reasons"] == {"time_gap": 2, "parameters_changed": 1} and m["resets"] == 3


def _snapshot(health: dict[str, object], **changes: object) -> object:
    from collections import Counter

    from parachute_ros.ros.estimator_status import FilterSnapshot, StatusLimits
    from parachute_ros.ros.guards import IntakeSnapshot, StreamIntake
    from parachute_ros.ros.warm import WarmState

    warm = WarmState(compile_expected=False, started=0.0)
    warm.finish(seconds=2.0)
    intake = IntakeSnapshot({"imu": StreamIntake("/imu/data", frame_id="imu_link"),
                             "baro": StreamIntake("/baro", frame_id="baro_link")}, 0.2, 0, 0, {}, False)
    base = dict(name="descent_estimator: Filter diagnostic updater", now=100.0, health=health, ready=True,
                warm=warm, enabled=True, mode="imu_baro", system="default", expects_baro=True,
                inputs_received=True, node_rejections={"imu": Counter(), "baro": Counter()},
                window_counts={"imu": Counter(), "baro": Counter()}, last_reset=None, period_s=1.0, jumps=0,
                published=0, withheld_non_finite=0, latency={"count": 0, "sum": 0.0, "max": 0.0},
                ordering="arrival", late_baro_fused=0, late_baro_worst_s=0.0, batch_max=1, pending=0,
                held_max=0, forced=0, passed_late=0, refused_parameter_changes=0, last_refusal="",
                last_estimate=None, intake=intake,
                limits=StatusLimits(reset_report_s=5.0, nis_min_samples=50, nis_mean_warn_ratio=3.0,
                                    rejection_warn_fraction=0.5))
    base.update(changes)
    return FilterSnapshot(**base)  # type: ignore[arg-type]


def test_filter_status_is_judged_from_a_snapshot_without_a_node() -> None:
    from parachute_ros.ros.estimator_status import filter_status

    def health(resets: int, accepted: int, gated: int, nis: float) -> dict[str, object]:
        return {"initialized": resets >= 0, "samples": {"imu": 100}, "sample_rejections": {},
                "sensors": {"baro": {"accepted": accepted, "rejected": {"gated": gated}, "nis_count": 60,
                                     "nis_mean": nis}},
                "resets": resets, "reset_reasons": {"gating_lockout_baro": resets} if resets else {}}

    first, _ = filter_status(_snapshot(health(0, 10, 0, 1.0)), None)  # type: ignore[arg-type]
    assert first.level == OK and first.message == "idle: no input yet"
    prev = health(0, 10, 0, 1.0)
    st, last_reset = filter_status(_snapshot(health(2, 12, 30, 4.0)), prev)  # type: ignore[arg-type]
    assert last_reset == (100.0, "estimator reset: gating_lockout_baro x2")
    assert st.level == WARN
    assert "filter reset 0.0 s ago: estimator reset: gating_lockout_baro x2" in st.message
    assert "baro innovations too large: mean NIS 4 over the last 60 values (expected 1)" in st.message
    assert "baro: 94% of measurements rejected in the last period (gated 30)" in st.message
    values = dict(st.values)
    assert values["intake.imu.frame_id"] == "imu_link" and values["reset_reasons.gating_lockout_baro"] == "2"
    waiting, _ = filter_status(_snapshot({**health(0, 0, 0, 1.0), "initialized": False}), None)  # type: ignore[arg-type]
    assert waiting.level == WARN and "not initialised yet: waiting for the first barometer sample" in waiting.message
