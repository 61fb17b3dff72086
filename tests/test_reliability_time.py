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

The gap statuses are judged on what the node saw when it reported (the last stamps it had received
and the silences in the same /diagnostics message), not on the wall time of the replay: a pause of
the test process (a full garbage collection: 0.87 s measured in a loaded suite) or of the node
shifts when a gap is noticed, or silences the IMU for a moment, but not what the node must then say.

In-process: the barometer's predicted-pressure uncertainty grows during its silence.
(The looped bag, a backwards jump of /clock, is tests/test_nodes_services.py
::test_looped_bag_resets_the_filter_through_the_clock_jump.)
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from estimator_data import make_drop
from nav_msgs.msg import Odometry
from nodes_harness import estimator, no_gc_pauses, stamp_ns, statuses
from parachute_ros_interfaces.msg import DescentEstimate
from reliability_harness import EPOCH_S, Feeder

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.model import atmosphere
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

IMU_GAP = (4.0, 6.0)  # s of the drop without IMU samples
BARO_GAP = (8.0, 18.0)  # s without barometer samples
ALL_GAP = (20.0, 23.0)  # s without anything (3 s: beyond limits.max_gap_s = 2 s)
END = 26.0  # s, length of the drop
RATE = 1.5
DIAG_PERIOD_S = 0.2  # s, node.diagnostics_period_s of the gap test
BARO_TIMEOUT_S = 1.0  # s, node.baro_timeout_s (config/estimator_node.yaml)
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


@dataclass(frozen=True)
class _Snapshot:
    """The filter and input topic statuses of one /diagnostics message: what the node saw then."""

    filt: dict[str, Any]
    imu: dict[str, Any]
    baro: dict[str, Any]
    t_imu: float  # drop time of the last /imu/data message the node had received, s
    t_baro: float  # same for /baro, s
    silence: dict[str, float]  # wall s since then, as the node reported it
    timeout: dict[str, float]  # node.<stream>_timeout_s, s

    def out(self, stream: str) -> bool:
        """Silent beyond its timeout by more than one report period (the filter status is computed
        just before the topic statuses, so at the timeout itself the two may disagree)."""
        return self.silence[stream] > self.timeout[stream] + DIAG_PERIOD_S

    def within(self, stream: str) -> bool:
        return self.silence[stream] <= self.timeout[stream]


def _snapshots(feeder: Feeder) -> list[_Snapshot]:
    out = []
    for m in feeder.get("/diagnostics"):
        by = {s["name"]: s for s in statuses([m], "descent_estimator: ")}
        f = by.get("descent_estimator: Filter diagnostic updater")
        imu, baro = by.get("descent_estimator: imu/data topic status"), by.get("descent_estimator: baro topic status")
        if f is None or imu is None or baro is None or any(
                "Last message stamp (s)" not in st["values"] for st in (imu, baro)):
            continue  # before the first message of an input
        out.append(_Snapshot(f, imu, baro, float(imu["values"]["Last message stamp (s)"]) - EPOCH_S,
                             float(baro["values"]["Last message stamp (s)"]) - EPOCH_S,
                             {k: float(v["values"]["Seconds since last message (wall)"]) for k, v in
                              (("imu", imu), ("baro", baro))},
                             {k: float(v["values"]["Timeout (s)"]) for k, v in (("imu", imu), ("baro", baro))}))
    return out


def _check_consistent(sn: _Snapshot) -> None:
    """The statuses say what the node's silences demand: a topic is ERROR exactly when silent beyond
    its timeout; an initialised filter WARNs naming the one silent input (with its silence), or "no
    input" when both are silent, and mentions no silence while both arrive."""
    for stream, st, topic in (("imu", sn.imu, "/imu/data"), ("baro", sn.baro, "/baro")):
        late = sn.silence[stream] > sn.timeout[stream]
        assert (st["level"] == 2) == late, (stream, sn.silence, st["message"])
        assert not late or f"no message on {topic} for {sn.silence[stream]:.1f} s" in st["message"], st["message"]
    if sn.filt["values"]["initialized"] != "true":
        return
    msg, level = sn.filt["message"], sn.filt["level"]
    if sn.out("imu") and sn.out("baro"):
        assert level == 1 and "no input for /imu/data" in msg and "/baro" in msg, (sn.silence, msg)
    elif sn.out("baro") and sn.within("imu"):
        x = re.search(r"/baro silent for ([0-9.]+) s: the filter runs on prediction", msg)
        assert level == 1 and x and abs(float(x[1]) - sn.silence["baro"]) <= DIAG_PERIOD_S, (sn.silence, msg)
    elif sn.out("imu") and sn.within("baro"):
        x = re.search(r"/imu/data silent for ([0-9.]+) s: the filter runs on prediction", msg)
        assert level == 1 and x and abs(float(x[1]) - sn.silence["imu"]) <= DIAG_PERIOD_S, (sn.silence, msg)
    elif sn.within("imu") and sn.within("baro"):
        assert "silent for" not in msg and "no input" not in msg, (sn.silence, msg)


def _reports_out(gap_wall_s: float, timeout_s: float) -> float:
    """Number of /diagnostics reports of a gap of ``gap_wall_s`` wall seconds in which the input
    is silent beyond ``timeout_s`` by more than a period (:meth:`_Snapshot.out`)."""
    return (gap_wall_s - timeout_s - DIAG_PERIOD_S) / DIAG_PERIOD_S


def _show(snaps: list[_Snapshot]) -> list[tuple[float, float, dict[str, float], int, str]]:
    return [(round(s.t_imu, 3), round(s.t_baro, 3), {k: round(v, 2) for k, v in s.silence.items()},
             s.filt["level"], s.filt["message"]) for s in snaps]


@pytest.mark.ros
@pytest.mark.slow
def test_gaps_and_timeouts_degrade_warn_and_recover(tmp_path: Path) -> None:
    d = make_drop("default", duration_s=END, imu_rate_hz=IMU_HZ)
    samples = [s for s in d.samples
               if not (isinstance(s, ImuSample) and _inside(s.t, IMU_GAP))
               and not (isinstance(s, BaroSample) and _inside(s.t, BARO_GAP)) and not _inside(s.t, ALL_GAP)]
    feeder = Feeder()
    feeder.subscribe("/estimate", DescentEstimate)
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    # the DescentEstimate with every estimate (node.estimate_rate_hz 0): the counts below are per sample
    node = estimator(tmp_path / "estimator.log", "-p", f"node.diagnostics_period_s:={DIAG_PERIOD_S}", "-p",
                     "node.reset_report_s:=1.0", "-p", "node.estimate_rate_hz:=0.0", estimator_yaml=_cfg(tmp_path))
    try:
        feeder.wait_for_node()
        # in two parts, so that the silence of everything lasts its full length in wall time
        # even when the replay ran late before it (one call would catch up across the gap)
        pre, post = [s for s in samples if s.t < ALL_GAP[0]], [s for s in samples if s.t >= ALL_GAP[1]]
        with no_gc_pauses():
            feeder.replay(pre, rate=RATE)
            time.sleep((post[0].t - pre[-1].t) / RATE)
            feeder.replay(post, rate=RATE)
        feeder.settle()
        time.sleep(0.5)
    finally:
        code = node.stop()
        feeder.close()
    assert code == 0, node.text()
    pitch = {stamp_ns(m) * 1e-9 - EPOCH_S: m.pitch_sigma for m in feeder.get("/estimate")}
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
    # the statuses below are judged on what the node saw when it reported (last stamps received,
    # wall silences, one /diagnostics message = one instant): a stalled test process or node, or a
    # node behind the replay, shifts when the node notices a gap but not what it must then say
    snaps = _snapshots(feeder)
    for sn in snaps:
        _check_consistent(sn)
    # IMU away, noticed: the filter WARNs "/imu/data silent for" and the topic is ERROR
    imu_gap = [sn for sn in snaps if sn.t_imu < IMU_GAP[0] <= sn.t_baro < IMU_GAP[1]]
    assert any(sn.out("imu") and sn.within("baro") for sn in imu_gap), _show(imu_gap)
    # barometer away: estimates at the IMU rate; noticed, the filter WARNs and the topic is ERROR
    in_gap = t[(t > BARO_GAP[0]) & (t < BARO_GAP[1])]
    assert len(in_gap) >= 0.9 * IMU_HZ * (BARO_GAP[1] - BARO_GAP[0])
    gap = [sn for sn in snaps if sn.t_baro < BARO_GAP[0] <= sn.t_imu < BARO_GAP[1]]
    noticed = [sn for sn in gap if sn.out("baro") and sn.within("imu")]
    # WARN "/baro silent for" (_check_consistent) in every report of the gap after the timeout
    assert len(noticed) >= 0.75 * _reports_out((BARO_GAP[1] - BARO_GAP[0]) / RATE, BARO_TIMEOUT_S), _show(gap)
    # barometer back, IMU on: OK, no reset
    after = [sn for sn in snaps if BARO_GAP[1] + 1.0 <= sn.t_baro < ALL_GAP[0] and sn.t_imu < ALL_GAP[0]
             and sn.within("imu") and sn.within("baro")]
    assert len(after) >= 0.75 * (ALL_GAP[0] - BARO_GAP[1] - 1.0) / RATE / DIAG_PERIOD_S, _show(after)
    assert all(sn.filt["level"] == 0 and sn.baro["level"] == 0 for sn in after), _show(after)
    assert after[-1].filt["values"]["resets"] == "0"
    alt = {stamp_ns(m) * 1e-9 - EPOCH_S: m.altitude for m in feeder.get("/estimate")}
    k = min(alt, key=lambda x: abs(x - (BARO_GAP[1] + 1.0)))
    assert abs(alt[k] - float(np.interp(k, d.truth["t"], d.truth["altitude"]))) < 25.0  # within the baro bias prior
    # everything silent: both topics ERROR, filter WARN "no input" (_check_consistent); then back:
    # reset (time_gap), OK, estimates again
    silent = [sn for sn in snaps if ALL_GAP[0] - 0.1 <= sn.t_imu < ALL_GAP[0] and ALL_GAP[0] - 0.1 <= sn.t_baro
              < ALL_GAP[0] and sn.out("imu") and sn.out("baro")]
    assert len(silent) >= 0.75 * _reports_out((ALL_GAP[1] - ALL_GAP[0]) / RATE, BARO_TIMEOUT_S), _show(
        [sn for sn in snaps if ALL_GAP[0] - 0.1 <= sn.t_imu < ALL_GAP[1]])
    assert len(t[t > ALL_GAP[1]]) >= 0.9 * (IMU_HZ + 25.0) * (END - ALL_GAP[1] - 0.5)
    final = [sn.filt for sn in snaps if sn.t_imu >= ALL_GAP[1] and sn.t_baro >= ALL_GAP[1]]
    assert final[-1]["values"]["reset_reasons.time_gap"] == "1"
    assert any("time_gap" in s["message"] for s in final)  # the reset is reported
    back = [sn for sn in snaps if sn.t_imu >= ALL_GAP[1] + 0.5 and sn.t_baro >= ALL_GAP[1] + 0.5
            and sn.within("imu") and sn.within("baro")]
    assert back and back[-1].imu["level"] == 0 and back[-1].baro["level"] == 0, _show(back)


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
