"""Wild header stamps (issue 20): a single bad stamp costs one sample, never a reset.

Found by fuzzing the node over DDS: one IMU message stamped 0.5 s ahead was accepted and the next
0.5 s of IMU and barometer samples refused as ``out_of_order``; a stamp with ``nanosec`` >= 1e9
was accepted; three messages stamped an hour back reset the filter; one message an hour off made
the topic-frequency status WARN while data flowed. In-process checks of each guard, then the
node over DDS with all of them.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from estimator_data import make_drop
from nodes_harness import estimator, stamp_ns

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.intake.stamps import StampGuard
from parachute_ros.core.sensors.samples import ImuSample
from parachute_ros.ros.stamp_lead import MIN_LEAD_S, LeadGuard

HOUR = 3600.0


class _Filter:
    initialized = True
    t = 100.0
    resets: list[str]

    def __init__(self) -> None:
        self.resets = []

    def reset(self, reason: str) -> None:
        self.resets.append(reason)


def _feed(guard: LeadGuard, stamps: list[float]) -> list[float]:
    """Admit IMU stamps through the guard as the node would, the filter time following what was
    admitted; returns the refused stamps."""
    filter_t, refused = stamps[0], []
    for t in stamps[1:]:
        if guard.admit("imu", t, filter_t, True):
            filter_t = max(filter_t, t)
        else:
            refused.append(t)
    return refused


def test_one_imu_stamp_half_a_second_ahead_costs_that_sample_only() -> None:
    stamps = [10.0 + i / 200.0 for i in range(400)]
    wild = [*stamps[:200], stamps[199] + 0.5, *stamps[200:]]
    assert _feed(LeadGuard(), wild) == [stamps[199] + 0.5]


def test_a_real_gap_costs_one_sample_and_the_stream_goes_on_from_it() -> None:
    before = [10.0 + i / 200.0 for i in range(200)]
    after = [before[-1] + 0.8 + i / 200.0 for i in range(50)]
    guard = LeadGuard()
    assert _feed(guard, before + after) == [after[0]]
    assert guard.limit_s == pytest.approx(MIN_LEAD_S)  # 10 x 5 ms is below the floor


def test_three_samples_an_hour_back_do_not_reset_the_filter() -> None:
    f = _Filter()
    guard = StampGuard()
    for burst in ([f.t - HOUR] * 3, [f.t - HOUR + 0.005 * i for i in range(3)]):
        for t in burst:
            assert guard.intercept(f, "imu", t, 2.0) is None  # the filter refuses them (out_of_order)
        assert f.resets == []
        guard.intercept(f, "imu", f.t + 0.005, 2.0)  # the stream goes on


def test_a_run_of_stamps_on_a_new_time_base_still_resets() -> None:
    f = _Filter()
    guard = StampGuard(confirmations=3, confirm_span_s=0.05)
    resets_after = []
    for i in range(8):  # 100 Hz, 100 s back: the run spans 0.05 s at its sixth sample
        assert guard.intercept(f, "imu", f.t - 100.0 + 0.01 * i + 1e-6, 2.0) is None
        resets_after.append(len(f.resets))
    assert resets_after == [0, 0, 0, 0, 0, 1, 1, 1]


def test_the_estimator_refuses_an_hour_back_three_times_without_a_reset() -> None:
    d = make_drop("default", duration_s=3.0, imu_rate_hz=100.0)
    est = DescentEstimator(d.filter_system, EstimatorConfig.defaults())
    for i, s in enumerate(d.samples):
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if i == len(d.samples) // 2:
            for k in range(3):
                est.process_imu(ImuSample(t=s.t - HOUR + 0.001 * k, accel=(0.0, 0.0, 9.8), gyro=(0.0, 0.0, 0.0)))
    h = est.health()
    assert h["resets"] == 0 and h["sample_rejections"]["imu"] == {"out_of_order": 3}


def test_a_stamp_with_nanosec_beyond_a_second_is_refused_by_name() -> None:
    from sensor_msgs.msg import Imu

    from parachute_ros.ros import conversions as cv

    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = 1000, 1_500_000_000
    with pytest.raises(cv.MessageRejectedError) as err:
        cv.imu_sample(m)
    assert err.value.reason == "stamp_nanosec_out_of_range"


def test_one_stamp_an_hour_off_does_not_change_the_topic_frequency() -> None:
    from parachute_ros.ros.diagnostics import OK, TopicMonitor

    for off in (HOUR, -HOUR):
        mon = TopicMonitor("/imu/data")
        for i in range(800):  # 200 Hz for 4 s of wall time
            mon.tick(1000.0 + i / 200.0, wall_s=50.0 + i / 200.0)
            if i == 400:
                mon.tick(1000.0 + i / 200.0 + off, wall_s=50.0 + i / 200.0)
        assert mon.frequency_hz(54.0) == pytest.approx(200.0, rel=1e-6)
        st = mon.status("imu", min_hz=100.0, max_hz=1000.0, timeout_s=0.5, expected=True, wall_s=54.0)
        assert st.level == OK, st.message


@pytest.mark.ros
@pytest.mark.slow
def test_the_node_pays_one_sample_per_wild_stamp_and_never_resets(tmp_path: Path) -> None:
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from reliability_harness import EPOCH_S, Feeder, imu_msg, stamp_of

    d = make_drop("default", duration_s=6.0, imu_rate_hz=100.0)
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    imu = [i for i, s in enumerate(d.samples) if isinstance(s, ImuSample)]
    at = {imu[150]: "ahead", imu[250]: "nanosec", imu[350]: "hour_back", imu[450]: "hour_ahead"}

    def inject(i: int, s: ImuSample | object) -> list[tuple[str, object]]:
        kind = at.get(i)
        if kind is None or not isinstance(s, ImuSample):
            return []
        t = s.t + EPOCH_S
        msgs = []
        for k in range(3 if kind == "hour_back" else 1):
            m = imu_msg(s)
            m.header.stamp = {"ahead": stamp_of(t + 0.5), "hour_ahead": stamp_of(t + HOUR),
                              "hour_back": stamp_of(t - HOUR + 0.005 * k),
                              "nanosec": Time(sec=int(t), nanosec=1_500_000_000)}[kind]
            msgs.append(("/imu/data", m))
        return msgs

    feeder = Feeder()
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", "-p", "node.diagnostics_period_s:=0.25", sim_time=False,
                     estimator_yaml=cfg)
    try:
        feeder.wait_for_node()
        feeder.replay(d.samples, rate=1.0, clock=False, inject=inject)
        feeder.settle()
        feeder.wait_value("samples.imu", len(imu) - 1, timeout=10.0)
        filt = feeder.filter_statuses()
        topics = [s for s in _statuses(feeder) if "imu/data topic status" in s["name"]]
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
    v = filt[-1]["values"]
    assert int(v["resets"]) == 0, v
    assert int(v["node_rejected.imu.stamp_jump_ahead"]) == 2  # +0.5 s and +1 h
    assert int(v["node_rejected.imu.stamp_nanosec_out_of_range"]) == 1
    assert int(v["sample_rejected.imu.out_of_order"]) == 3  # the hour back, nothing else
    assert int(v.get("node_rejected.imu.lost_before_node", 0)) == 0
    good = {round((s.t + EPOCH_S) * 1e9) for s in d.samples if isinstance(s, ImuSample)}
    estimated = {stamp_ns(m) for m in feeder.get("/estimate/odometry")} & good
    before_init = int(v.get("sample_rejected.imu.before_init", 0))
    assert len(estimated) == len(good) - before_init - int(v.get("node_rejected.imu.overload_shed", 0))
    assert not [s["message"] for s in topics if "Frequency" in s["message"]]


def _statuses(feeder: object) -> list[dict[str, object]]:
    from nodes_harness import statuses

    return statuses(feeder.get("/diagnostics"), "descent_estimator: ")  # type: ignore[attr-defined]


def test_a_hole_left_by_messages_lost_before_the_node_costs_nothing_more() -> None:
    stamps = [10.0 + i / 400.0 for i in range(400)]
    guard, filter_t, refused = LeadGuard(), stamps[0], []
    for i, t in enumerate(stamps[1:200] + stamps[300:], start=1):
        dropped = 100 if i >= 200 else 0  # the intake counted 100 messages lost before the one after the hole
        if guard.admit("imu", t, filter_t, True, dropped=dropped):
            filter_t = t
        else:
            refused.append(t)
    assert refused == []
