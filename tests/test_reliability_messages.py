"""Bad IMU and barometer messages: refused, counted by reason, and without effect on the estimate.

In-process (hypothesis): messages built from the good samples of a simulated drop, with one to
three faults of the catalogue (tests/reliability_faults.py) each, go through the node's
conversions and the estimator exactly as the node calls them. Every one is refused, counted, and
the estimates of the good samples that follow are bit-for-bit those of the run without them.
Arbitrary messages (every field drawn) never raise and never give a non-finite estimate.

Over DDS: the whole catalogue published from this process between the good messages to a
``descent_estimator`` in its own process (sim time from our ``/clock``): the node stays up,
publishes nothing non-finite, counts every message under its reason in ``/diagnostics`` and its
estimates at the good stamps equal the offline filter run on the good samples only.
"""

from __future__ import annotations

import copy
import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from estimator_data import make_drop
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from nodes_harness import estimator, stamp_ns
from parachute_ros_interfaces.msg import DescentEstimate
from reliability_faults import ALL_FAULTS, BARO_FAULTS, IMU_FAULTS, NODE_ONLY, Fault
from reliability_harness import EPOCH_S, Feeder, baro_msg, imu_msg, odometry_is_finite

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.spikes import SPIKE_MAX_S
from parachute_ros.ros import conversions as cv
from parachute_ros.ros.estimate_message import is_finite as estimate_is_finite

Sample = ImuSample | BaroSample
SNAPSHOT_AT = 250  # good samples before the faults (2 s of a 100 Hz IMU + 25 Hz baro drop: initialised)


@lru_cache(maxsize=1)
def _drop() -> Any:
    return make_drop("default", duration_s=6.0, seed=3)


def _message(s: Sample) -> tuple[str, Any]:
    return ("imu", imu_msg(s)) if isinstance(s, ImuSample) else ("baro", baro_msg(s))


def _as_node_sees(s: Sample) -> Sample:
    """The sample the node builds from our message of ``s`` (stamp = integer ns * 1e-9)."""
    kind, m = _message(s)
    return cv.imu_sample(m) if kind == "imu" else cv.baro_sample(m)


@lru_cache(maxsize=1)
def _good() -> list[Sample]:
    return [_as_node_sees(s) for s in _drop().samples]


def _feed(est: DescentEstimator, s: Sample) -> Any:
    return est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)


def _new_estimator() -> DescentEstimator:
    return DescentEstimator(_drop().filter_system, EstimatorConfig.defaults())


@lru_cache(maxsize=1)
def _clean() -> tuple[DescentEstimator, list[Any]]:
    """Snapshot after SNAPSHOT_AT good samples, and the estimates of every good sample."""
    est = _new_estimator()
    outs, snapshot = [], None
    for i, s in enumerate(_good()):
        if i == SNAPSHOT_AT:
            snapshot = copy.deepcopy(est)
        outs.append(_feed(est, s))
    assert snapshot is not None and snapshot.initialized
    return snapshot, outs


def _bad_message(faults: list[Fault], last_good: dict[str, float], after: Sample) -> tuple[str, Any]:
    """A message of ``faults[0].stream`` built from the next good sample of that stream (stamped just
    after ``after``) with every fault applied in turn."""
    kind = faults[0].stream
    template = next(s for s in _good() if s.t > after.t and isinstance(s, ImuSample) == (kind == "imu"))
    base = ImuSample(**{**_fields(template), "t": after.t + 1e-4 - EPOCH_S}) if kind == "imu" else \
        BaroSample(**{**_fields(template), "t": after.t + 1e-4 - EPOCH_S})
    _, msg = _message(base)
    for f in faults:
        f.mutate(msg, last_good[kind])
    return kind, msg


def _fields(s: Sample) -> dict[str, Any]:
    return {k: getattr(s, k) for k in s.__slots__}


def _through_node_path(est: DescentEstimator, kind: str, msg: Any) -> tuple[str | None, Any]:
    """What the node does with a message, minus DDS, clock and frame checks: (refusal reason, estimate)."""
    try:
        sample = cv.imu_sample(msg) if kind == "imu" else cv.baro_sample(msg)
    except cv.MessageRejectedError as r:
        return r.reason, None
    before = dict(est.health()["sample_rejections"][kind])
    out = _feed(est, sample)
    after = est.health()["sample_rejections"][kind]
    grown = [k for k in after if after[k] != before.get(k, 0)]
    return (grown[0] if grown else None), out


CORE_FAULTS = [f for f in ALL_FAULTS if f.name not in NODE_ONLY]


@pytest.mark.parametrize("fault", CORE_FAULTS, ids=lambda f: f.name)
def test_each_fault_alone_is_refused_with_its_reason(fault: Fault) -> None:
    snapshot, clean = _clean()
    est = copy.deepcopy(snapshot)
    good = _good()
    last = {"imu": max(s.t for s in good[:SNAPSHOT_AT] if isinstance(s, ImuSample)),
            "baro": max(s.t for s in good[:SNAPSHOT_AT] if isinstance(s, BaroSample))}
    kind, msg = _bad_message([fault], last, good[SNAPSHOT_AT - 1])
    reason, out = _through_node_path(est, kind, msg)
    assert (reason, out) == (fault.in_core, None)
    outs = [_feed(est, s) for s in good[SNAPSHOT_AT:SNAPSHOT_AT + 10]]
    assert outs == clean[SNAPSHOT_AT:SNAPSHOT_AT + 10]  # the state never saw it


@st.composite
def bursts(draw: Any) -> tuple[int, list[list[Fault]]]:
    offset = draw(st.integers(min_value=0, max_value=12))
    burst = []
    for _ in range(draw(st.integers(min_value=1, max_value=8))):
        stream = draw(st.sampled_from(["imu", "baro"]))
        pool = [f for f in CORE_FAULTS if f.stream == stream]
        burst.append(draw(st.lists(st.sampled_from(pool), min_size=1, max_size=3)))
    return offset, burst


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bursts())
def test_bursts_of_bad_messages_are_all_refused_and_change_nothing(case: tuple[int, list[list[Fault]]]) -> None:
    offset, burst = case
    snapshot, clean = _clean()
    good = _good()
    est = copy.deepcopy(snapshot)
    start = SNAPSHOT_AT + offset
    for s in good[SNAPSHOT_AT:start]:
        _feed(est, s)
    last = {"imu": max(s.t for s in good[:start] if isinstance(s, ImuSample)),
            "baro": max(s.t for s in good[:start] if isinstance(s, BaroSample))}
    refused = 0
    for faults in burst:
        kind, msg = _bad_message(faults, last, good[start - 1])
        reason, out = _through_node_path(est, kind, msg)
        assert out is None and reason is not None, [f.name for f in faults]
        refused += 1
    assert refused == len(burst)
    outs = [_feed(est, s) for s in good[start:start + 20]]
    assert outs == clean[start:start + 20]


finite = st.floats(allow_nan=True, allow_infinity=True, width=64)
odd = st.one_of(finite, st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, 9.80665, 101325.0]))


@st.composite
def arbitrary_message(draw: Any) -> tuple[str, Any]:
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import FluidPressure, Imu

    stamp = Time(sec=draw(st.integers(min_value=-(2**31), max_value=2**31 - 1)),
                 nanosec=draw(st.integers(min_value=0, max_value=2**32 - 1)))
    if draw(st.booleans()):
        m = Imu()
        m.header.stamp = stamp
        for vec in (m.linear_acceleration, m.angular_velocity):
            vec.x, vec.y, vec.z = draw(odd), draw(odd), draw(odd)
        o = m.orientation
        o.x, o.y, o.z, o.w = draw(odd), draw(odd), draw(odd), draw(odd)
        for name in ("orientation_covariance", "angular_velocity_covariance", "linear_acceleration_covariance"):
            setattr(m, name, draw(st.lists(odd, min_size=9, max_size=9)))
        return "imu", m
    m = FluidPressure()
    m.header.stamp = stamp
    m.fluid_pressure, m.variance = draw(odd), draw(odd)
    return "baro", m


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # |1e300 vector| is inf: refused
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(arbitrary_message(), min_size=1, max_size=8))
def test_arbitrary_messages_never_raise_nor_give_non_finite_estimates(messages: list[tuple[str, Any]]) -> None:
    snapshot, _ = _clean()
    est = copy.deepcopy(snapshot)
    good = _good()
    n_before = sum(est.health()["samples"].values())
    converted = 0
    for kind, msg in messages:
        try:
            sample = cv.imu_sample(msg) if kind == "imu" else cv.baro_sample(msg)
        except cv.MessageRejectedError:
            continue
        converted += 1
        out = _feed(est, sample)
        assert out is None or cv.estimate_is_finite(out)
    assert sum(est.health()["samples"].values()) == n_before + converted  # each one seen and accounted for
    # The core moves its time to an accepted stamp up to limits.max_gap_s ahead and refuses what is
    # older (out_of_order; the node's stamp-lead guard refuses such a lone stamp before it gets
    # here, ros/stamp_lead.py), and the spike test takes a pressure level held for SPIKE_MAX_S as
    # the new level: the good samples from SPIKE_MAX_S after the filter time estimate again.
    # (A barometer sample stamped 1.34 s ahead at 1000 Pa makes the good samples stamped before it
    # out_of_order and the barometer samples of the next second pressure spikes.)
    later = [s for s in good[SNAPSHOT_AT:] if s.t > est.t + SPIKE_MAX_S][:50]
    assert len(later) == 50
    outs = [_feed(est, s) for s in later]
    assert all(o is None or cv.estimate_is_finite(o) for o in outs)
    assert sum(o is not None for o in outs) >= 40  # estimating again from the good samples
    x = est.x
    assert all(math.isfinite(v) for v in x)


# ---- over DDS --------------------------------------------------------------------------------
INJECT_FIRST, INJECT_EVERY = 100, 11


def _schedule() -> dict[int, Fault]:
    """Good-sample index -> the fault published right after it (the whole catalogue, spread out)."""
    good = _good()
    plan: dict[int, Fault] = {}
    i = INJECT_FIRST
    for fault in (*IMU_FAULTS, *BARO_FAULTS):
        plan[i] = fault
        i += INJECT_EVERY
    assert i < len(good) - 50
    return plan


@pytest.mark.ros
@pytest.mark.slow
def test_bad_messages_over_dds_are_counted_and_never_reach_the_estimate(tmp_path: Path) -> None:
    good = _good()
    plan = _schedule()
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    feeder = Feeder()
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/estimate", DescentEstimate)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", estimator_yaml=cfg)
    last = {"imu": 0.0, "baro": 0.0}

    def inject(i: int, s: Sample) -> list[tuple[str, Any]]:
        last["imu" if isinstance(s, ImuSample) else "baro"] = s.t + EPOCH_S
        fault = plan.get(i)
        if fault is None:
            return []
        _, msg = _bad_message([fault], last, _as_node_sees(s))
        return [("/imu/data" if fault.stream == "imu" else "/baro", msg)]

    try:
        feeder.wait_for_node()
        feeder.replay(_drop().samples, rate=1.0, inject=inject)
        feeder.settle()
        n_good = len(good)
        feeder.wait_for(lambda: feeder.value("samples.imu") + feeder.value("samples.baro")
                        + sum(feeder.value(f"node_rejected.{k}.{r}") for k in ("imu", "baro")
                              for r in ("zero_stamp", "stamp_in_future", "wrong_frame_id", "accel_not_provided",
                                        "gyro_not_provided", "bad_variance"))
                        >= n_good + len(plan), 10.0, "every message accounted for in the diagnostics")
        assert node.proc.poll() is None, node.text()
        values = feeder.last_filter()["values"]
        assert values["intake.imu.lost_before_node"] == "0" and values["intake.baro.lost_before_node"] == "0"
        expected: dict[str, int] = {}
        for fault in plan.values():
            key = f"{'node_rejected' if fault.where == 'node' else 'sample_rejected'}.{fault.stream}.{fault.reason}"
            expected[key] = expected.get(key, 0) + 1
        got = {k: int(values.get(k, "0")) for k in expected}
        assert got == expected
        assert int(values["samples.imu"]) == sum(isinstance(s, ImuSample) for s in good) + sum(
            f.stream == "imu" and f.where == "filter" for f in plan.values())
        odo = feeder.get("/estimate/odometry")
        assert odo and all(odometry_is_finite(m) for m in odo)
        assert feeder.get("/estimate") and all(estimate_is_finite(m) for m in feeder.get("/estimate"))
        # the estimates at the good stamps are those of the offline filter on the good samples alone
        offline_est = _new_estimator()
        offline = {}
        for s in good:
            e = _feed(offline_est, s)
            if e is not None:
                offline[round(s.t * 1e9)] = e
        live = {stamp_ns(m): m for m in odo}
        assert set(live) <= set(offline)
        assert len(live) >= 0.97 * len(offline)
        worst = max(abs(m.pose.pose.position.z - offline[k].altitude) for k, m in live.items())
        assert worst < 1e-9
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
