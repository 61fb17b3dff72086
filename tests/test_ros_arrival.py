"""Arrival ordering of the live node (core/intake/arrival.py): IMU never held, late barometer fused.

Without DDS: :class:`ArrivalOrder` and :class:`LateBaro` directly, and a ``DescentEstimatorNode``
created in this process and driven through its own callback with a barometer message delivered
behind later IMU messages.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from functools import lru_cache
from typing import Any

import pytest
from estimator_data import make_drop
from hypothesis import given
from hypothesis import strategies as st
from nodes_harness import estimator_node_in_process
from reliability_harness import EPOCH_S, baro_msg, imu_msg

from parachute_ros.core.intake.arrival import ArrivalOrder, LateBaro
from parachute_ros.core.sensors.samples import BaroSample, ImuSample


@given(st.integers(100, 400), st.integers(10, 50), st.integers(0, 10**6))
def test_no_imu_sample_is_released_after_a_later_barometer_sample(imu_hz: int, baro_hz: int, seed: int) -> None:
    """Any interleaving of the two (each in stamp order): the filter never sees an IMU stamp
    before a barometer stamp it has already processed, so no IMU sample is refused."""
    rng = random.Random(seed)
    streams = ([("imu", round(100.0 + i / imu_hz, 6)) for i in range(80)],
               [("baro", round(100.0 + 0.0007 + i / baro_hz, 6)) for i in range(12)])
    arrivals, idx = [], [0, 0]
    while idx[0] < len(streams[0]) or idx[1] < len(streams[1]):
        k = rng.choice([i for i in (0, 1) if idx[i] < len(streams[i])])
        arrivals.append(streams[k][idx[k]])
        idx[k] += 1
    m = ArrivalOrder(use_imu=True, silent_s=1e9, startup_wait_s=1e9)
    out: list[tuple[str, float]] = []
    for i, (name, t) in enumerate(arrivals):
        out += m.push(name, t, (name, t), now=i * 1e-4)
    out += m.drain()
    assert sorted(out) == sorted(arrivals)
    filter_t = -1.0
    late = 0
    for name, t in out:
        if name == "imu":
            assert t >= filter_t
        elif t < filter_t:
            late += 1  # a barometer sample behind the filter: fused at the filter time by the node
        filter_t = max(filter_t, t)
    assert late == m.passed_late


def test_imu_goes_at_once_and_barometer_waits_for_the_imu_stream() -> None:
    m = ArrivalOrder(use_imu=True, silent_s=0.25, startup_wait_s=0.5, flush_period_s=0.02)
    assert m.push("imu", 1.000, "i1", now=0.0) == ["i1"]
    assert m.push("baro", 1.004, "b1", now=0.001) == []  # the IMU may still deliver 1.0025
    assert m.push("imu", 1.0025, "i2", now=0.002) == ["i2"]
    assert m.push("imu", 1.005, "i3", now=0.003) == ["b1", "i3"]  # stamp order
    assert m.push("baro", 1.0075, "b2", now=0.004) == []
    assert m.push("imu", 1.0075, "i4", now=0.005) == ["i4", "b2"]  # IMU first on equal stamps
    assert m.push("baro", 1.006, "late", now=0.006) == ["late"] and m.passed_late == 1
    assert len(m) == 0


def test_a_silent_imu_stops_holding_but_a_busy_executor_is_not_silence() -> None:
    m = ArrivalOrder(use_imu=True, silent_s=0.25, startup_wait_s=0.5, flush_period_s=0.02)
    m.push("imu", 1.0, "i1", now=0.0)
    assert m.push("baro", 1.02, "b1", now=0.01) == []
    assert m.flush(now=0.02) == []  # IMU quiet for 20 ms: not silent yet
    assert m.push("baro", 1.04, "b2", now=0.30) == ["b1", "b2"]  # 0.3 s and two baro samples
    m2 = ArrivalOrder(use_imu=True, silent_s=0.25, startup_wait_s=0.5, flush_period_s=0.02)
    m2.push("imu", 1.0, "i1", now=0.0)
    m2.push("baro", 1.02, "b1", now=0.01)
    assert m2.flush(now=0.02) == []
    assert m2.flush(now=0.50) == []  # the flush itself ran 0.48 s late: the executor was busy
    assert m2.flush(now=0.52) == ["b1"]  # on time, nothing arrived for 0.51 s: silence


def test_barometer_before_any_imu_waits_for_the_start_up_window() -> None:
    m = ArrivalOrder(use_imu=True, silent_s=0.25, startup_wait_s=0.5, flush_period_s=0.02)
    assert m.push("baro", 1.0, "b1", now=0.0) == []
    assert m.flush(now=0.02) == []
    assert m.push("imu", 0.999, "i1", now=0.03) == ["i1", ] and len(m) == 1  # b1 is later than i1
    assert m.push("imu", 1.001, "i2", now=0.04) == ["b1", "i2"]
    only_baro = ArrivalOrder(use_imu=False)
    assert only_baro.push("baro", 1.0, "b", now=0.0) == ["b"]


def test_imu_stamps_jumping_back_release_the_old_time_base_first() -> None:
    m = ArrivalOrder(use_imu=True, silent_s=1e9, startup_wait_s=1e9, jump_s=2.0)
    m.push("imu", 100.0, "i1", now=0.0)
    m.push("baro", 100.01, "b1", now=0.001)
    assert m.push("imu", 1.0, "new", now=0.002) == ["b1", "new"] and m.restarts == 1
    assert m.push("baro", 1.01, "b2", now=0.003) == []  # ordered on the new time base
    assert m.push("imu", 1.0125, "i2", now=0.004) == ["b2", "i2"]


def test_late_barometer_within_tolerance_is_fused_at_the_filter_time_and_counted() -> None:
    lb = LateBaro(tolerance_s=0.05)
    assert lb.stamp_for(1.000, 0.990, True) == 1.000  # not late
    assert lb.stamp_for(1.020, 1.045, True) == 1.045 and (lb.fused, lb.worst_s) == (1, pytest.approx(0.025))
    assert lb.stamp_for(1.040, 1.045, True) == 1.040  # a second one at the same filter time: not fused
    assert lb.stamp_for(1.060, 1.200, True) == 1.060 and lb.fused == 1  # 0.14 s late: refused by the filter
    assert lb.stamp_for(1.080, 1.090, False) == 1.080  # filter not initialised
    lb2 = LateBaro(tolerance_s=0.05)
    lb2.stamp_for(2.0, 2.01, True)
    assert lb2.stamp_for(2.0, 2.02, True) == 2.01  # a duplicate stays a duplicate (same filter time)
    assert lb2.stamp_for(1.99, 2.02, True) == 1.99  # older than the previous one: out of order


# ---- the node, in this process -------------------------------------------------------------
@lru_cache(maxsize=1)
def _drop() -> Any:
    return make_drop("default", duration_s=3.0, imu_rate_hz=100.0, seed=3)


@pytest.fixture(name="node")
def _node() -> Iterator[Any]:
    yield from estimator_node_in_process()


def test_node_fuses_a_barometer_message_delivered_behind_later_imu_messages(node: Any) -> None:
    samples = list(_drop().samples)
    # every barometer message after 1 s is delivered behind the first IMU message stamped after it
    order: list[ImuSample | BaroSample] = []
    held: list[BaroSample] = []
    lateness: list[float] = []  # s, IMU stamp minus barometer stamp
    for s in samples:
        if isinstance(s, BaroSample) and s.t >= 1.0:
            held.append(s)
            continue
        order.append(s)
        if isinstance(s, ImuSample):
            lateness += [s.t - b.t for b in held if b.t < s.t]
            order += [b for b in held if b.t < s.t]
            held = [b for b in held if b.t >= s.t]
    late = [b for b in samples if isinstance(b, BaroSample) and b.t >= 1.0 and b not in held]
    for s in order:
        msg = imu_msg(s) if isinstance(s, ImuSample) else baro_msg(s)
        node._on_message("imu" if isinstance(s, ImuSample) else "baro", msg, {})
    node._process(node.merger.drain())
    h = node.estimator.health()
    n_late = len(late)
    assert n_late >= 15
    assert node.late_baro.fused == n_late  # each one late by less than an IMU period (10 ms)
    assert node.late_baro.worst_s == pytest.approx(max(lateness), abs=1e-6)
    assert h["sensors"]["baro"].get("rejected", {}).get("out_of_order", 0) == 0
    assert h["sample_rejections"].get("imu", {}) == {}  # no IMU sample lost to the ordering
    assert h["sensors"]["baro"]["accepted"] >= n_late
    values = dict(node._filter_status().values)
    assert values["late_baro.fused"] == str(n_late) and values["ordering"] == "arrival"
    assert node.last_estimate.t == pytest.approx(samples[-1].t + EPOCH_S, abs=0.011)


class _Queue:
    """A subscription whose queue holds ``msgs`` (what ``batch`` uses of an rclpy Subscription)."""

    msg_type, raw = None, False

    def __init__(self, msgs: list[Any]) -> None:
        self.q = list(msgs)
        self.handle = self

    def __enter__(self) -> _Queue:
        return self

    def __exit__(self, *_: object) -> None:
        return None

    def take_message(self, _type: Any, _raw: bool) -> Any:
        return (self.q.pop(0), {"n": len(self.q)}) if self.q else None


def _msg(t: float) -> Any:
    from types import SimpleNamespace

    ns = round(t * 1e9)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9)))


def _stamps(out: list[tuple[str, Any, Any]]) -> list[tuple[str, float]]:
    return [(s, round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 4)) for s, m, _ in out]


def test_a_callback_takes_both_queues_and_merges_them_by_stamp_keeping_each_in_arrival_order() -> None:
    from parachute_ros.core.intake.batching import InputBatcher

    imu = _Queue([_msg(t) for t in (1.0025, 1.0050, 0.5000, 1.0075)])  # 0.5: a stamp fault, kept after 1.005
    baro = _Queue([_msg(t) for t in (1.0000, 1.0050, 1.0200)])
    b = InputBatcher({"imu": imu, "baro": baro}, max_take=10)
    out = b.take("imu", _msg(1.0000), {"n": "callback"})
    assert _stamps(out) == [("imu", 1.0), ("baro", 1.0), ("imu", 1.0025), ("imu", 1.005), ("imu", 0.5),
                            ("baro", 1.005), ("imu", 1.0075), ("baro", 1.02)]
    assert out[0][2] == {"n": "callback"} and imu.q == [] and baro.q == [] and len(b) == 0
    assert _stamps(b.take("baro", _msg(1.04), {})) == [("baro", 1.04)]  # queues empty: just this one


def test_a_queue_not_emptied_holds_back_the_other_inputs_later_messages() -> None:
    from parachute_ros.core.intake.batching import InputBatcher

    imu = _Queue([_msg(1.0 + 0.0025 * i) for i in range(9)])  # 1.0 ... 1.02
    baro = _Queue([_msg(t) for t in (1.004, 1.024)])
    b = InputBatcher({"imu": imu, "baro": baro}, max_take=3)

    def callback() -> list[tuple[str, Any, Any]]:  # the executor takes one IMU message and calls back
        return b.take("imu", *imu.take_message(None, False))

    out = callback()  # 1.0, then IMU up to 1.0075 (3 more) and both baro messages
    assert _stamps(out) == [("imu", 1.0), ("imu", 1.0025), ("baro", 1.004), ("imu", 1.005), ("imu", 1.0075)]
    assert len(b) == 1  # baro 1.024 waits: the IMU queue may hold earlier stamps
    out = callback()  # 1.01, then 3 more (to 1.0175)
    assert _stamps(out) == [("imu", 1.01), ("imu", 1.0125), ("imu", 1.015), ("imu", 1.0175)]
    out = callback()  # 1.02, the IMU queue is empty: nothing holds the barometer back
    assert _stamps(out) == [("imu", 1.02), ("baro", 1.024)] and len(b) == 0 and b.batch_max == 5


def test_messages_held_back_by_a_queue_emptied_at_the_limit_are_released_by_a_poll() -> None:
    from parachute_ros.core.intake.batching import InputBatcher

    imu = _Queue([_msg(1.0025), _msg(1.005)])
    baro = _Queue([_msg(1.008)])
    b = InputBatcher({"imu": imu, "baro": baro}, max_take=2)
    assert _stamps(b.take("imu", _msg(1.0), {})) == [("imu", 1.0), ("imu", 1.0025), ("imu", 1.005)]
    assert len(b) == 1 and imu.q == []  # two taken: the IMU queue might have held more
    assert _stamps(b.poll()) == [("baro", 1.008)] and len(b) == 0
