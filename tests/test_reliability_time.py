"""Time faults: input gaps, sensor timeouts, stamps that jump back, sim time before the first /clock.

Over DDS (a ``descent_estimator`` process fed from this one, see tests/reliability_harness.py):

* IMU silent 2 s while the barometer goes on, then barometer silent 10 s while the IMU goes on:
  the estimates continue (prediction for the silent sensor), the filter status WARNs naming the
  silent topic, the topic status is ERROR past its timeout, the pitch standard deviation grows
  while the IMU is away and falls back when it returns; no reset.
* both inputs silent beyond their timeouts: ERROR on both topics and WARN "no input"; when the
  data return (stamps 4 s later: a gap beyond ``limits.max_gap_s``) the filter re-initialises
  (reset ``time_gap``), the topics go back to OK and the estimates resume.
* stamps that jump back 100 s without any clock to follow (use_sim_time false): the filter resets
  (``stamps_jumped_back``), reports it, and estimates again on the new stamps.
* use_sim_time true and no /clock yet: the node estimates from the header stamps and reports;
  the first /clock changes nothing.

In-process: the barometer's predicted-pressure uncertainty grows during its silence.
(The looped bag, a backwards jump of /clock, is tests/test_nodes_services.py
::test_looped_bag_resets_the_filter_through_the_clock_jump.)
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from estimator_data import make_drop
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from nodes_harness import estimator, stamp_ns, statuses
from reliability_harness import EPOCH_S, Feeder

from parachute_ros.core import atmosphere
from parachute_ros.core.estimator import DescentEstimator, EstimatorConfig
from parachute_ros.core.measurements import BaroSample, ImuSample

IMU_GAP = (4.0, 6.0)  # s of the drop without IMU samples
BARO_GAP = (8.0, 18.0)  # s without barometer samples
ALL_GAP = (20.0, 23.0)  # s without anything (3 s: beyond limits.max_gap_s = 2 s)
END = 26.0  # s, length of the drop
RATE = 1.5
IMU_HZ = 40.0  # with 25 Hz baro at RATE: about 100 samples/s, which the node keeps up with on a loaded machine


def _cfg(tmp_path: Path) -> Path:
    path = tmp_path / "estimator.yaml"
    path.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    return path


def _inside(t: float, gap: tuple[float, float]) -> bool:
    return gap[0] <= t < gap[1]


def test_barometer_silence_grows_the_predicted_pressure_uncertainty() -> None:
    d = make_drop("default", duration_s=BARO_GAP[1] + 1.2, imu_rate_hz=50.0)
    est = DescentEstimator(d.filter_system, EstimatorConfig.defaults())
    lo = est.layout
    std: dict[float, float] = {}
    for s in d.samples:
        if isinstance(s, BaroSample) and _inside(s.t, BARO_GAP):
            continue
        assert (est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)) is not None or s.t < 0.1
        if isinstance(s, ImuSample) and round(s.t, 2) in (7.9, 13.0, 17.9, 19.0):
            h = float(est.x[lo.altitude])
            jac = np.zeros(lo.n)
            jac[lo.altitude] = atmosphere.pressure(h + 0.5) - atmosphere.pressure(h - 0.5)  # Pa/m
            jac[lo.index("baro_bias")] = 1.0
            std[round(s.t, 2)] = math.sqrt(float(jac @ est.P @ jac))
    # std of the predicted pressure (Pa) before, in, at the end of the silence, and after it
    assert std[7.9] < 1.0 and 2.0 * std[7.9] < std[13.0] < std[17.9]
    assert std[17.9] > 5.0 * std[7.9]
    assert std[19.0] < 2.0 * std[7.9]
    assert est.health()["resets"] == 0


def _wall_of(marks: list[tuple[float, float]], t: float) -> float:
    """Wall time at which the replay reached drop time ``t`` (s): from the last sample before it."""
    ts = np.array([m[0] for m in marks])
    i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(marks) - 1))
    return float(marks[i][1] + (t - ts[i]) / RATE)


def _between(feeder: Feeder, topic: str, prefix: str, w0: float, w1: float) -> list[dict[str, Any]]:
    with feeder._lock:
        msgs = [m for w, m in feeder.messages[topic] if w0 <= w <= w1]
    return statuses(msgs, prefix)


@pytest.mark.ros
@pytest.mark.slow
def test_gaps_and_timeouts_degrade_warn_and_recover(tmp_path: Path) -> None:
    d = make_drop("default", duration_s=END, imu_rate_hz=IMU_HZ)
    samples = [s for s in d.samples
               if not (isinstance(s, ImuSample) and _inside(s.t, IMU_GAP))
               and not (isinstance(s, BaroSample) and _inside(s.t, BARO_GAP)) and not _inside(s.t, ALL_GAP)]
    feeder = Feeder()
    for topic in ("/estimate/pitch", "/estimate/altitude"):
        feeder.subscribe(topic, Vector3Stamped)
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    # the pitch scalar with every estimate (node.scalar_rate_hz 0): the counts below are per sample
    node = estimator(tmp_path / "estimator.log", "-p", "node.diagnostics_period_s:=0.2", "-p",
                     "node.reset_report_s:=1.0", "-p", "node.scalar_rate_hz:=0.0", estimator_yaml=_cfg(tmp_path))
    marks: list[tuple[float, float]] = []
    try:
        feeder.wait_for_node()
        feeder.replay(samples, rate=RATE, inject=lambda i, s: marks.append((s.t, time.monotonic())) or [])
        feeder.settle()
        time.sleep(0.5)
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
    pitch = {stamp_ns(m) * 1e-9 - EPOCH_S: m.vector.y for m in feeder.get("/estimate/pitch")}
    t = np.array(sorted(pitch))
    std = np.array([pitch[k] for k in t])

    def at(t0: float) -> float:
        return float(std[np.searchsorted(t, t0)])

    # IMU away: estimates go on (one per barometer sample), pitch uncertainty grows, then recovers
    in_gap = t[(t > IMU_GAP[0]) & (t < IMU_GAP[1])]
    assert len(in_gap) >= 0.9 * 25 * (IMU_GAP[1] - IMU_GAP[0])
    before, mid, peak = at(IMU_GAP[0] - 0.05), at(0.5 * (IMU_GAP[0] + IMU_GAP[1])), at(IMU_GAP[1] - 0.05)
    assert before < mid < peak and peak > 2.0 * before, (before, mid, peak)  # grows all through the gap
    assert at(IMU_GAP[1] + 0.5) < 0.6 * peak and at(IMU_GAP[1] + 2.0) < 1.5 * before, [
        (round(a, 3), round(b, 4)) for a, b in zip(t, std, strict=True) if IMU_GAP[1] - 0.1 < a < IMU_GAP[1] + 2][::10]
    w0, w1 = _wall_of(marks, IMU_GAP[0] + 1.0), _wall_of(marks, IMU_GAP[1])
    filt = _between(feeder, "/diagnostics", "descent_estimator: Filter", w0, w1)
    assert any(s["level"] == 1 and "/imu/data silent for" in s["message"] and "prediction" in s["message"]
               for s in filt), [s["message"] for s in filt]
    topic = _between(feeder, "/diagnostics", "descent_estimator: imu/data topic", w0, w1)
    assert any(s["level"] == 2 and "no message on /imu/data for" in s["message"] for s in topic)
    # barometer away: estimates at the IMU rate, WARN and ERROR, then OK again
    in_gap = t[(t > BARO_GAP[0]) & (t < BARO_GAP[1])]
    assert len(in_gap) >= 0.9 * IMU_HZ * (BARO_GAP[1] - BARO_GAP[0])
    w0, w1 = _wall_of(marks, BARO_GAP[0] + 2.0), _wall_of(marks, BARO_GAP[1])
    filt = _between(feeder, "/diagnostics", "descent_estimator: Filter", w0, w1)
    assert filt and all("/baro silent for" in s["message"] for s in filt[1:]), [s["message"] for s in filt]
    topic = _between(feeder, "/diagnostics", "descent_estimator: baro topic", w0, w1)
    assert topic and all(s["level"] == 2 for s in topic[1:])
    w0, w1 = _wall_of(marks, BARO_GAP[1] + 1.0), _wall_of(marks, ALL_GAP[0])
    after = _between(feeder, "/diagnostics", "descent_estimator: baro topic", w0, w1)
    assert after and all(s["level"] == 0 for s in after)
    filt = _between(feeder, "/diagnostics", "descent_estimator: Filter", w0, w1)
    assert filt and all(s["level"] == 0 for s in filt) and filt[-1]["values"]["resets"] == "0"
    alt = {stamp_ns(m) * 1e-9 - EPOCH_S: m.vector.x for m in feeder.get("/estimate/altitude")}
    k = min(alt, key=lambda x: abs(x - (BARO_GAP[1] + 1.0)))
    assert abs(alt[k] - float(np.interp(k, d.truth["t"], d.truth["altitude"]))) < 25.0  # within the baro bias prior
    # everything silent: both topics ERROR, filter WARN; then back: reset (time_gap), OK, estimates again
    w0, w1 = _wall_of(marks, ALL_GAP[0]) + 1.2, _wall_of(marks, ALL_GAP[1]) - 0.05
    for name in ("imu/data", "baro"):
        topic = _between(feeder, "/diagnostics", f"descent_estimator: {name} topic", w0, w1)
        assert topic and all(s["level"] == 2 and "no message on" in s["message"] for s in topic), name
    filt = _between(feeder, "/diagnostics", "descent_estimator: Filter", w0, w1)
    assert filt and all(s["level"] == 1 and "no input for" in s["message"] for s in filt)
    assert len(t[t > ALL_GAP[1]]) >= 0.9 * (IMU_HZ + 25.0) * (END - ALL_GAP[1] - 0.5)
    w0 = _wall_of(marks, ALL_GAP[1] + 0.5)
    final = _between(feeder, "/diagnostics", "descent_estimator: Filter", w0, math.inf)
    assert final[-1]["values"]["reset_reasons.time_gap"] == "1"
    assert any("time_gap" in s["message"] for s in final)  # the reset is reported
    for name in ("imu/data", "baro"):
        topic = _between(feeder, "/diagnostics", f"descent_estimator: {name} topic", w0, _wall_of(marks, END))
        assert topic and topic[-1]["level"] == 0, name


@pytest.mark.ros
@pytest.mark.slow
def test_stamps_jumping_back_without_a_clock_reset_the_filter(tmp_path: Path) -> None:
    d = make_drop("default", duration_s=8.0, imu_rate_hz=IMU_HZ)
    jump_at, back = 4.0, 100.0
    feeder = Feeder()
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", "-p", "node.diagnostics_period_s:=0.25", sim_time=False,
                     estimator_yaml=_cfg(tmp_path))
    try:
        feeder.wait_for_node()
        before = [s for s in d.samples if s.t < jump_at]
        after = [s for s in d.samples if s.t >= jump_at]
        feeder.replay(before, rate=RATE, clock=False)
        feeder.replay(after, rate=RATE, clock=False, t_offset=EPOCH_S - back)
        feeder.settle()
        feeder.wait_for(lambda: feeder.value("reset_reasons.stamps_jumped_back") >= 1, 5.0, "the reset")
        filt = feeder.filter_statuses()
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
    assert any(s["level"] == 1 and "stamps_jumped_back" in s["message"] for s in filt)
    last = filt[-1]["values"]
    assert int(last["sample_rejected.imu.out_of_order"]) + int(last.get("sample_rejected.baro.out_of_order", 0)) <= 6
    stamps = [stamp_ns(m) * 1e-9 for m in feeder.get("/estimate/odometry")]
    late = [x for x in stamps if x < EPOCH_S + jump_at - back + 10.0]
    # estimates on the new time base: nearly one per sample after the jump
    assert len(late) >= 0.9 * len([s for s in d.samples if s.t >= jump_at])
    assert late == sorted(late)


@pytest.mark.ros
@pytest.mark.slow
def test_sim_time_before_the_first_clock_message(tmp_path: Path) -> None:
    d = make_drop("default", duration_s=4.0, imu_rate_hz=IMU_HZ)
    feeder = Feeder()
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", "-p", "node.diagnostics_period_s:=0.25", sim_time=True,
                     estimator_yaml=_cfg(tmp_path))
    try:
        feeder.wait_for_node()
        first = [s for s in d.samples if s.t < 2.0]
        feeder.replay(first, rate=RATE, clock=False)  # no /clock at all yet
        feeder.settle()
        n_before = len(feeder.get("/estimate/odometry"))
        diag_before = feeder.get("/diagnostics")
        feeder.replay([s for s in d.samples if s.t >= 2.0], rate=RATE, clock=True)
        feeder.settle()
        filt = feeder.filter_statuses()
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
    assert n_before >= 0.9 * len(first)  # estimated from the header stamps alone
    assert diag_before and all(m.header.stamp.sec == 0 for m in diag_before)  # reported, on a clock at 0
    last = filt[-1]["values"]
    assert last["resets"] == "0" and "node_rejected.imu.stamp_in_future" not in last
    stamps = [stamp_ns(m) for m in feeder.get("/estimate/odometry")]
    assert stamps == sorted(stamps) and len(stamps) >= 0.9 * len(d.samples)
