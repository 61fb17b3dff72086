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

Every count is cumulative since the node started (including filters replaced by a parameter
change): samples, accepted and rejected measurements by sensor and reason, samples refused by
the node before the filter (``node_rejected.*``), resets by reason, covariance repairs.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

from parachute_ros.core.estimation.health import DIMENSIONS
from parachute_ros.ros.diagnostics import OK, WARN, Status
from parachute_ros.ros.guards import report as intake_report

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


def filter_status(node: Any) -> Status:
    name = f"{node.get_name()}: Filter diagnostic updater"
    st = Status(name)
    h = node.totals.merged(node.estimator.health())
    now = time.monotonic()
    prev = getattr(node, "_diag_prev", None)
    node._diag_prev = h
    # ---- resets the node did not initiate itself (estimator's own reasons)
    if prev is not None and h["resets"] > prev["resets"]:
        new = Counter(h["reset_reasons"]) - Counter(prev["reset_reasons"])
        if node.last_reset is None or now - node.last_reset[0] > node.diagnostics.timer.timer_period_ns * 1e-9:
            node.last_reset = (now, "estimator reset: " + ", ".join(f"{k} x{v}" for k, v in new.items()))
    st.add("ready", node.ready)
    w = node.warm
    st.add("warm_up.compile_expected", w.compile_expected)
    st.add("warm_up.seconds", round(w.seconds if w.seconds is not None else now - w.started, 3))
    st.add("warm_up.compiled", w.compiled)
    if w.error:
        st.add("warm_up.error", w.error)
    st.add("enabled", node.enabled)
    st.add("initialized", h.get("initialized", False))
    st.add("state", h.get("mode", "descent"))  # waiting, still (not yet released: zero velocity), descent
    st.add("mode", node.cfg.mode)
    st.add("system", node.system.name)
    for kind, n in h.get("samples", {}).items():
        st.add(f"samples.{kind}", n)
    for kind, reasons in h.get("sample_rejections", {}).items():
        for reason, n in sorted(reasons.items()):
            st.add(f"sample_rejected.{kind}.{reason}", n)
    for stream, reasons in node.node_rejections.items():
        for reason, n in sorted(reasons.items()):
            st.add(f"node_rejected.{stream}.{reason}", n)
    for sensor, s in h.get("sensors", {}).items():
        st.add(f"{sensor}.accepted", s["accepted"])
        for reason, n in sorted(s["rejected"].items()):
            st.add(f"{sensor}.rejected.{reason}", n)
        for key in ("nis_count", "nis_mean", "nis_in_band_fraction"):
            if s.get(key) is not None:
                st.add(f"{sensor}.{key}", s[key])
    st.add("resets", h["resets"])
    for reason, n in sorted(h["reset_reasons"].items()):
        st.add(f"reset_reasons.{reason}", n)
    st.add("last reset", node.last_reset[1] if node.last_reset else "none")
    st.add("time jumps", node.jumps)
    st.add("covariance repairs", h.get("repairs", 0))
    st.add("initializations", h.get("initializations", 0))
    st.add("published estimates", node.published)
    st.add("withheld non-finite estimates", node.withheld_non_finite)
    lat = node.latency
    if lat["count"]:
        st.add("latency mean (ms)", 1e3 * lat["sum"] / lat["count"])
        st.add("latency max (ms)", 1e3 * lat["max"])
    st.add("ordering", node.p.text("node.ordering"))
    st.add("late_baro.fused", node.late_baro.fused)
    st.add("late_baro.worst_lateness_ms", 1e3 * node.late_baro.worst_s)
    st.add("intake: most messages per callback", node.batcher.batch_max)
    st.add("intake: pending messages", len(node.batcher))
    st.add("ordering: max held samples", node.merger.held_max)
    st.add("ordering: forced out (too many held)", node.merger.forced)
    st.add("ordering: passed on late", node.merger.passed_late)
    st.add("refused parameter changes", node._guard.refused)
    if node._guard.last_refusal:
        st.add("last refused parameter change", node._guard.last_refusal)
    e = node.last_estimate
    if e is not None:
        st.add("last estimate stamp (s)", e.t)
        for key, value in e.parameters.items():
            st.add(f"state.{key}", value)
    intake_report(node, st)  # loss, overload, frames, silent inputs (guards.py)
    _judge(node, st, h, prev, now)
    return st


def _judge(node: Any, st: Status, h: dict[str, Any], prev: dict[str, Any] | None, now: float) -> None:
    p = node.p
    if not node.ready:
        w = node.warm
        st.report(WARN, ("not ready: compiling the filter step (numba cache cold; run `parachute-ros warmup` once "
                         "after installing)" if w.compile_expected else "not ready: loading the compiled filter step")
                  + f", {now - w.started:.0f} s so far; inputs not subscribed yet")
    if not node.enabled:
        st.report(WARN, "estimator disabled (~/enable): samples are dropped")
    received = any(m.count for k, m in node.monitors.items() if k != "output")
    if node.enabled and received and not h.get("initialized", False):
        st.report(WARN, "not initialised yet: waiting for the first "
                        + ("barometer sample" if node.expected["baro"] else "IMU sample"))
    if node.last_reset is not None and now - node.last_reset[0] <= p.number("node.reset_report_s"):
        st.report(WARN, f"filter reset {now - node.last_reset[0]:.1f} s ago: {node.last_reset[1]}")
    min_n = p.integer("node.nis_min_samples")
    for sensor, s in h.get("sensors", {}).items():
        mean, dim = s.get("nis_mean"), DIMENSIONS.get(sensor, 1)
        if (mean is not None and s.get("nis_count", 0) >= min_n
                and mean > p.number("node.nis_mean_warn_ratio") * dim):
            st.report(WARN, f"{sensor} innovations too large: mean NIS {mean:.3g} over the last "
                            f"{s['nis_count']} values (expected {dim}); filter overconfident or model wrong")
        if prev is None:
            continue
        ps = prev["sensors"].get(sensor, {"accepted": 0, "rejected": {}})
        d_acc = s["accepted"] - ps["accepted"]
        d_bad = _bad(s["rejected"]) - _bad(ps["rejected"])
        total = d_acc + d_bad
        if total > 0 and d_bad / total > p.number("node.rejection_warn_fraction"):
            reasons = Counter(s["rejected"]) - Counter(ps["rejected"])
            st.report(WARN, f"{sensor}: {100 * d_bad / total:.0f}% of measurements rejected in the last "
                            "period (" + ", ".join(f"{k} {v}" for k, v in reasons.items() if k not in NOT_BAD)
                            + ")")
    for stream, counts in node.window_counts.items():
        n, bad = counts["received"], counts["rejected_by_node"]
        if n and bad / n > p.number("node.rejection_warn_fraction"):
            st.report(WARN, f"{stream}: {bad} of {n} messages refused by the node in the last period "
                            f"({dict(node.node_rejections[stream])})")
    if st.level == OK:
        e = node.last_estimate
        if e is not None and h.get("initialized", False):
            st.message = (f"tracking: altitude {e.altitude:.1f} m, descent rate {e.descent_rate:.2f} m/s, "
                          f"pitch {math.degrees(e.theta):.1f} deg")
        else:
            st.message = "idle: no input yet"


def topic_status(node: Any, stream: str) -> Status:
    p = node.p
    mon = node.monitors[stream]
    name = f"{node.get_name()}: {mon.topic.lstrip('/')} topic status"
    ros_now = node.get_clock().now().nanoseconds * 1e-9
    if stream == "output":
        expected = any(m.count for k, m in node.monitors.items() if k != "output")
        st: Status = mon.status(name, min_hz=0.0, max_hz=math.inf, timeout_s=max(
            p.number("node.imu_timeout_s"), p.number("node.baro_timeout_s")), expected=expected,
            ros_now_s=ros_now)
        return st
    out: Status = mon.status(name, min_hz=p.number(f"node.{stream}_min_rate_hz"),
                             max_hz=p.number(f"node.{stream}_max_rate_hz"),
                             timeout_s=p.number(f"node.{stream}_timeout_s"), expected=node.expected[stream],
                             ros_now_s=ros_now)
    return out
