"""The ``descent_estimator`` diagnostics: filter health and per-topic status.

Filter status (``"descent_estimator: Filter diagnostic updater"``) levels:

* WARN: not ready yet (the warm-up loads or, with a cold numba cache, compiles the filter step;
  the inputs are not subscribed meanwhile); disabled through ``~/enable``; not initialised
  while inputs arrive; a reset within the last ``node.reset_report_s`` (the message says why:
  time jump, service, parameters, the estimator's own reasons); a sensor whose mean NIS over its recent values exceeds
  ``node.nis_mean_warn_ratio`` times its dimension (overconfident filter; a small NIS, a
  conservative filter, is reported in the values but not flagged); more than ``node.rejection_warn_fraction`` of a
  sensor's samples rejected during the last period;
* OK otherwise, with the current altitude, descent rate and pitch in the message.

The still stretch's sensor calibration (``calibration.status``: waiting, off, applied, kept,
not_applied; ``calibration.text`` says what or why; ``calibration.still_s``; the values
``calibration.applied.*``, ``calibration.found.*`` and ``calibration.kept.*`` with the reason) is
reported as values, at OK.

Every count is cumulative since the node started (including filters replaced by a parameter
change): samples, accepted and rejected measurements by sensor and reason, samples refused by
the node before the filter (``node_rejected.*``), resets by reason, covariance repairs.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from parachute_ros.core.estimation.health import DIMENSIONS
from parachute_ros.core.estimation.outputs import Estimate
from parachute_ros.core.estimation3d.spatial_estimate import SpatialEstimate
from parachute_ros.ros.diagnostics import OK, WARN, Status, TopicMonitor
from parachute_ros.ros.guards import IntakeSnapshot, intake_report
from parachute_ros.ros.warm import WarmState

SENSORS = ("accel", "gyro", "baro", "orientation")
NOT_BAD = ("before_init", "mode", "still")  # rejections that do not indicate a problem


class HealthTotals:
    """Counts of estimators retired by a parameter change, added to the live one's."""

    def __init__(self) -> None:
        self.samples: Counter[str] = Counter()
        self.sample_rejections: dict[str, Counter[str]] = {}
        self.accepted: Counter[str] = Counter()
        self.rejected: dict[str, Counter[str]] = {}
        self.reset_reasons: Counter[str] = Counter()
        self.repairs = 0
        self.initializations = 0

    def retire(self, h: dict[str, Any]) -> None:
        self.samples.update(h.get("samples", {}))
        for kind, reasons in h.get("sample_rejections", {}).items():
            self.sample_rejections.setdefault(kind, Counter()).update(reasons)
        for name, s in h.get("sensors", {}).items():
            self.accepted[name] += int(s.get("accepted", 0))
            self.rejected.setdefault(name, Counter()).update(s.get("rejected", {}))
        self.reset_reasons.update(h.get("reset_reasons", {}))
        self.repairs += int(h.get("repairs", 0))
        self.initializations += int(h.get("initializations", 0))

    def note_reset(self, reason: str) -> None:
        self.reset_reasons[reason] += 1

    def merged(self, h: dict[str, Any]) -> dict[str, Any]:
        out = dict(h)
        out["samples"] = dict(self.samples + Counter(h.get("samples", {})))
        out["sample_rejections"] = {
            kind: dict(self.sample_rejections.get(kind, Counter()) + Counter(r))
            for kind, r in h.get("sample_rejections", {}).items()}
        sensors = {}
        for name, s in h.get("sensors", {}).items():
            s2 = dict(s)
            s2["accepted"] = int(s.get("accepted", 0)) + self.accepted[name]
            s2["rejected"] = dict(self.rejected.get(name, Counter()) + Counter(s.get("rejected", {})))
            sensors[name] = s2
        out["sensors"] = sensors
        reasons = self.reset_reasons + Counter(h.get("reset_reasons", {}))
        out["reset_reasons"] = dict(reasons)
        out["resets"] = sum(reasons.values())
        out["repairs"] = self.repairs + int(h.get("repairs", 0))
        out["initializations"] = self.initializations + int(h.get("initializations", 0))
        return out


def _bad(rejected: dict[str, int]) -> int:
    return sum(v for k, v in rejected.items() if k not in NOT_BAD)


@dataclass(frozen=True)
class StatusLimits:
    """The node parameters the judgement uses (``node.*``, msg_docs/topics.md)."""

    reset_report_s: float  # a reset is reported for this long, wall s
    nis_min_samples: int  # NIS values before a mean NIS is judged
    nis_mean_warn_ratio: float  # WARN above this times the sensor's dimension
    rejection_warn_fraction: float  # WARN above this fraction rejected in a period


@dataclass(frozen=True)
class FilterSnapshot:
    """What the filter status shows, taken from the node once per diagnostics period
    (``DescentEstimatorNode.filter_snapshot``); the status code reads nothing else."""

    name: str  # the status name
    now: float  # time.monotonic(), s
    health: dict[str, Any]  # the estimator's health merged with the retired ones' (HealthTotals)
    ready: bool
    warm: WarmState
    enabled: bool
    mode: str  # estimator mode (imu_baro, imu_only, baro_only)
    system: str
    expects_baro: bool  # the mode uses the barometer
    inputs_received: bool  # an input message arrived since the start
    node_rejections: dict[str, Counter[str]]  # stream -> reason -> count, cumulative
    window_counts: dict[str, Counter[str]]  # stream -> received / rejected_by_node, this period
    last_reset: tuple[float, str] | None  # (wall s, text) of the last reset the node knows of
    period_s: float  # diagnostics period, s
    jumps: int
    published: int
    withheld_non_finite: int
    latency: dict[str, float]  # count, sum (s), max (s)
    ordering: str  # node.ordering
    late_baro_fused: int
    late_baro_worst_s: float
    batch_max: int  # most messages taken in one callback
    pending: int  # messages waiting in the batcher
    held_max: int  # ordering: most samples held
    forced: int  # ordering: forced out
    passed_late: int  # ordering: passed on late
    refused_parameter_changes: int
    last_refusal: str
    last_estimate: Estimate | SpatialEstimate | None
    intake: IntakeSnapshot
    limits: StatusLimits


def filter_status(snap: FilterSnapshot, prev: dict[str, Any] | None) -> tuple[Status, tuple[float, str] | None]:
    """The filter status of ``snap``; ``prev``: the health of the previous period (None at the
    first). Returns the status and the reset the node should remember: ``snap.last_reset``, or a
    reset the estimator made on its own since ``prev`` (its reasons as the text)."""
    st = Status(snap.name)
    h, now = snap.health, snap.now
    last_reset = snap.last_reset
    # ---- resets the node did not initiate itself (estimator's own reasons)
    if prev is not None and h["resets"] > prev["resets"]:
        new = Counter(h["reset_reasons"]) - Counter(prev["reset_reasons"])
        if last_reset is None or now - last_reset[0] > snap.period_s:
            last_reset = (now, "estimator reset: " + ", ".join(f"{k} x{v}" for k, v in new.items()))
    st.add("ready", snap.ready)
    w = snap.warm
    st.add("warm_up.compile_expected", w.compile_expected)
    st.add("warm_up.seconds", round(w.seconds if w.seconds is not None else now - w.started, 3))
    st.add("warm_up.compiled", w.compiled)
    if w.error:
        st.add("warm_up.error", w.error)
    st.add("enabled", snap.enabled)
    st.add("initialized", h.get("initialized", False))
    st.add("state", h.get("mode", "descent"))  # waiting, still (not yet released: zero velocity), descent
    st.add("mode", snap.mode)
    st.add("system", snap.system)
    for kind, n in h.get("samples", {}).items():
        st.add(f"samples.{kind}", n)
    for kind, reasons in h.get("sample_rejections", {}).items():
        for reason, n in sorted(reasons.items()):
            st.add(f"sample_rejected.{kind}.{reason}", n)
    for stream, reasons in snap.node_rejections.items():
        for reason, n in sorted(reasons.items()):
            st.add(f"node_rejected.{stream}.{reason}", n)
    for sensor, s in h.get("sensors", {}).items():
        st.add(f"{sensor}.accepted", s["accepted"])
        for reason, n in sorted(s["rejected"].items()):
            st.add(f"{sensor}.rejected.{reason}", n)
        for key in ("nis_count", "nis_mean", "nis_in_band_fraction"):
            if s.get(key) is not None:
                st.add(f"{sensor}.{key}", s[key])
    _calibration(h.get("calibration"), st)
    st.add("resets", h["resets"])
    for reason, n in sorted(h["reset_reasons"].items()):
        st.add(f"reset_reasons.{reason}", n)
    st.add("last reset", last_reset[1] if last_reset else "none")
    st.add("time jumps", snap.jumps)
    st.add("covariance repairs", h.get("repairs", 0))
    st.add("initializations", h.get("initializations", 0))
    st.add("published estimates", snap.published)
    st.add("withheld non-finite estimates", snap.withheld_non_finite)
    lat = snap.latency
    if lat["count"]:
        st.add("latency mean (ms)", 1e3 * lat["sum"] / lat["count"])
        st.add("latency max (ms)", 1e3 * lat["max"])
    st.add("ordering", snap.ordering)
    st.add("late_baro.fused", snap.late_baro_fused)
    st.add("late_baro.worst_lateness_ms", 1e3 * snap.late_baro_worst_s)
    st.add("intake: most messages per callback", snap.batch_max)
    st.add("intake: pending messages", snap.pending)
    st.add("ordering: max held samples", snap.held_max)
    st.add("ordering: forced out (too many held)", snap.forced)
    st.add("ordering: passed on late", snap.passed_late)
    st.add("refused parameter changes", snap.refused_parameter_changes)
    if snap.last_refusal:
        st.add("last refused parameter change", snap.last_refusal)
    e = snap.last_estimate
    if e is not None:
        st.add("last estimate stamp (s)", e.t)
        for key, value in e.parameters.items():
            st.add(f"state.{key}", value)
    intake_report(snap.intake, st)  # loss, overload, frames, silent inputs (guards.py)
    _judge(snap, st, prev, last_reset)
    return st, last_reset


def _calibration(report: dict[str, Any] | None, st: Status) -> None:
    """The still stretch's calibration (core/estimation/still_calibration.py): status, text,
    seconds, the gyro bias, the values applied and found, the ones kept and why."""
    if not report:
        return
    for key in ("status", "text", "still_s", "gyro_bias_rps", "gyro_bias_std_rps"):
        if key in report:
            st.add(f"calibration.{key}", report[key])
    for group in ("applied", "found", "kept"):
        for name, value in sorted(report.get(group, {}).items()):
            if not isinstance(value, float) or math.isfinite(value):
                st.add(f"calibration.{group}.{name}", value)


def _judge(snap: FilterSnapshot, st: Status, prev: dict[str, Any] | None,
           last_reset: tuple[float, str] | None) -> None:
    h, now, lim = snap.health, snap.now, snap.limits
    if not snap.ready:
        w = snap.warm
        st.report(WARN, ("not ready: compiling the filter step (numba cache cold; run `parachute-ros warmup` once "
                         "after installing)" if w.compile_expected else "not ready: loading the compiled filter step")
                  + f", {now - w.started:.0f} s so far; inputs not subscribed yet")
    if not snap.enabled:
        st.report(WARN, "estimator disabled (~/enable): samples are dropped")
    if snap.enabled and snap.inputs_received and not h.get("initialized", False):
        st.report(WARN, "not initialised yet: waiting for the first "
                        + ("barometer sample" if snap.expects_baro else "IMU sample"))
    if last_reset is not None and now - last_reset[0] <= lim.reset_report_s:
        st.report(WARN, f"filter reset {now - last_reset[0]:.1f} s ago: {last_reset[1]}")
    for sensor, s in h.get("sensors", {}).items():
        mean, dim = s.get("nis_mean"), DIMENSIONS.get(sensor, 1)
        if (mean is not None and s.get("nis_count", 0) >= lim.nis_min_samples
                and mean > lim.nis_mean_warn_ratio * dim):
            st.report(WARN, f"{sensor} innovations too large: mean NIS {mean:.3g} over the last "
                            f"{s['nis_count']} values (expected {dim}); filter overconfident or model wrong")
        if prev is None:
            continue
        ps = prev["sensors"].get(sensor, {"accepted": 0, "rejected": {}})
        d_acc = s["accepted"] - ps["accepted"]
        d_bad = _bad(s["rejected"]) - _bad(ps["rejected"])
        total = d_acc + d_bad
        if total > 0 and d_bad / total > lim.rejection_warn_fraction:
            reasons = Counter(s["rejected"]) - Counter(ps["rejected"])
            st.report(WARN, f"{sensor}: {100 * d_bad / total:.0f}% of measurements rejected in the last "
                            "period (" + ", ".join(f"{k} {v}" for k, v in reasons.items() if k not in NOT_BAD)
                            + ")")
    for stream, counts in snap.window_counts.items():
        n, bad = counts["received"], counts["rejected_by_node"]
        if n and bad / n > lim.rejection_warn_fraction:
            st.report(WARN, f"{stream}: {bad} of {n} messages refused by the node in the last period "
                            f"({dict(snap.node_rejections[stream])})")
    if st.level == OK:
        e = snap.last_estimate
        if e is not None and h.get("initialized", False):
            attitude = (f"tilt {math.degrees(e.tilt):.1f} deg, spin {math.degrees(e.spin_rate):.0f} deg/s"
                        if isinstance(e, SpatialEstimate) else f"pitch {math.degrees(e.theta):.1f} deg")
            st.message = (f"tracking: altitude {e.altitude:.1f} m, descent rate {e.descent_rate:.2f} m/s, "
                          f"{attitude}")
        else:
            st.message = "idle: no input yet"


@dataclass(frozen=True)
class TopicLimits:
    """Rate band (Hz) and silence timeout (s) of one topic; the output has no band."""

    min_hz: float
    max_hz: float
    timeout_s: float
    expected: bool  # the mode uses it (the output: an input arrived)


def topic_status(name: str, monitor: TopicMonitor, limits: TopicLimits, ros_now_s: float) -> Status:
    """The status of one topic (rate, silence, stamps) from its monitor."""
    out: Status = monitor.status(name, min_hz=limits.min_hz, max_hz=limits.max_hz, timeout_s=limits.timeout_s,
                                 expected=limits.expected, ros_now_s=ros_now_s)
    return out
