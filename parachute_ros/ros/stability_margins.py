"""``stability_margins``: predicted pitch-plane stability at the current flight condition.

Run: ``stability_margins --ros-args --params-file config/stability.yaml`` (or ``python -m
parachute_ros.ros.stability_margins``). Subscribes ``estimate``
(``parachute_ros_interfaces/DescentEstimate`` of ``descent_estimator``: altitude, speed, spin
rate and, with ``learned_constants``, the learned states and their covariance); at ``rate_hz``
(wall clock) it runs :func:`parachute_ros.core.stability.margins.analyze` at the latest altitude
(density there, V0 of the trim) — with ``learned_constants`` and learned states in the estimate,
:func:`parachute_ros.core.identification.learned.learned_margins` (the system as identified so
far, with 1 sigma) — and publishes the result under ``stability/`` (and, for
``ground_altitude_m``, the system file's under ``stability/ground/``): ``margins``
(``parachute_ros_interfaces/StabilityMargins``, :mod:`.margins_message`), the complete
``to_json_dict()`` object as ``std_msgs/String`` JSON on ``report`` (identical to
``parachute-ros stability --json`` for the same system and altitude) and ``/diagnostics`` whose
levels follow the ``thresholds.*`` parameters. Topics and parameters: msg_docs/topics.md.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter
from collections.abc import Mapping
from typing import Any

from parachute_ros_interfaces.msg import DescentEstimate, StabilityMargins
from std_msgs.msg import String

from parachute_ros.core.errors import ConfigError, ParachuteError
from parachute_ros.core.identification.learned import filter_reference, learned_margins, learned_states
from parachute_ros.core.stability.margins import analyze
from parachute_ros.ros import conversions as cv
from parachute_ros.ros.diagnostics import DiagnosticsPublisher, Status, TopicMonitor
from parachute_ros.ros.margins_message import stability_margins
from parachute_ros.ros.params import Guard, ParameterError, ParameterNode, Value, Values, declare
from parachute_ros.ros.runtime import log, reliable, replace_timer, run_node, steady_clock
from parachute_ros.ros.share import use_installed_config
from parachute_ros.ros.stability_params import BASE_SPECS, NODE_SPECS, build_system, set_specs
from parachute_ros.ros.stability_status import margin_status

OUTPUT_QOS = reliable(10)
PREFIXES = ("stability/", "stability/ground/")
ESTIMATE_TOPIC = "estimate"
THRESHOLDS = ("growth_rate_warn_per_s", "growth_rate_error_per_s", "damping_ratio_warn",
              "cn_alpha_margin_warn")


class StabilityMarginsNode(ParameterNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("stability_margins", **kwargs)
        base = declare(self, BASE_SPECS + NODE_SPECS, strict=False)
        try:
            file_system, _ = build_system(base)
            self.specs = BASE_SPECS + NODE_SPECS + set_specs(file_system)
        except ConfigError as err:
            raise ParameterError(str(err)) from err
        self.p = Values(base)
        self.compute_time = {"sum": 0.0, "max": 0.0}
        self.p.update(declare(self, set_specs(file_system), known=[s.name for s in self.specs]))
        try:
            self.system, self.overrides = build_system(self.p)
            self.ground = self._analyze(self.system, self.p.number("ground_altitude_m"))
        except ParachuteError as err:
            raise ParameterError(str(err)) from err
        self.current: dict[str, Any] | None = None
        self.altitude: tuple[float, Any, str] | None = None  # (m, stamp, frame_id)
        self.speed: float | None = None
        self.spin_rate = 0.0  # rad/s, of the latest estimate
        self.learned: tuple[dict[str, float], Any] | None = None  # (log-scales, covariance) of it
        self.last_refused: str | None = None
        self.computed_for: Any = None
        self.failures: Counter[str] = Counter()
        self.last_error: str | None = None
        self.computations = 0
        self._guard = Guard(self, self.specs, self._validate, self._apply)
        self.sub_alt = self.create_subscription(DescentEstimate, ESTIMATE_TOPIC, self._on_estimate, OUTPUT_QOS)
        self.pub_margins = {prefix: self.create_publisher(StabilityMargins, f"{prefix}margins", OUTPUT_QOS)
                            for prefix in PREFIXES}
        self.pub_report = {prefix: self.create_publisher(String, f"{prefix}report", OUTPUT_QOS)
                           for prefix in PREFIXES}
        self.monitor = TopicMonitor(self.sub_alt.topic_name)
        self.timer = self.create_timer(1.0 / self.p.number("rate_hz"), self._tick, clock=steady_clock())
        name = self.get_name()
        self.diagnostics = DiagnosticsPublisher(self, [
            (f"{name}: pitch stability at the current altitude", self._status_current),
            (f"{name}: pitch stability at ground level", self._status_ground),
            (f"{name}: {self.sub_alt.topic_name.lstrip('/')} topic status", self._status_input),
        ], period_s=self.p.number("diagnostics_period_s"))
        log(self).info(f"system {self.system.name!r} (set: {self.overrides or 'none'}); "
                               f"ground level {self.p['ground_altitude_m']} m")

    def _analyze(self, system: Any, altitude_m: float) -> dict[str, Any]:
        t0 = time.perf_counter()
        j = analyze(system, altitude_m=altitude_m, pade_order=self.p.integer("pade_order")).to_json_dict()
        dt = time.perf_counter() - t0
        self.compute_time["sum"] += dt
        self.compute_time["max"] = max(self.compute_time["max"], dt)
        return j

    def _analyze_learned(self, altitude_m: float, scales: dict[str, float], cov: Any) -> dict[str, Any]:
        t0 = time.perf_counter()
        ref = filter_reference(self.p.text("learned.apparent_mass"), k11=self.p.number("learned.k11"),
                               k33=self.p.number("learned.k33"))
        j = learned_margins(self.system, scales, cov, altitude_m=altitude_m,
                            pade_order=self.p.integer("pade_order"), k_reference=ref).to_json_dict()
        dt = time.perf_counter() - t0
        self.compute_time["sum"] += dt
        self.compute_time["max"] = max(self.compute_time["max"], dt)
        return j

    def _thresholds(self) -> dict[str, float]:
        return {k: self.p.number(f"thresholds.{k}") for k in THRESHOLDS}

    # ---- callbacks -------------------------------------------------------------------------
    def _on_estimate(self, msg: DescentEstimate) -> None:
        try:
            h = float(msg.altitude)
            if not -1000.0 <= h <= 80000.0:  # the estimator never publishes NaN; absurd values are refused
                self.failures["absurd_altitude"] += 1
                return
            spin = float(msg.spin_rate)
            if not math.isfinite(spin):
                self._refuse("non_finite_spin_rate", f"spin_rate {spin!r}")
                return
            learned = None
            if self.p["learned_constants"]:
                try:
                    scales, cov = learned_states(msg.state_names, msg.state, msg.covariance)
                except ConfigError as err:  # the whole estimate is refused; the last result stands
                    self._refuse("bad_learned_state", str(err))
                    return
                learned = (scales, cov) if scales else None
            self.monitor.tick(cv.stamp_s(msg.header.stamp))
            self.altitude = (h, msg.header.stamp, msg.header.frame_id)
            self.speed = float(msg.speed)
            self.spin_rate = spin
            self.learned = learned
        except Exception as err:
            self.failures[f"exception_{type(err).__name__}"] += 1

    def _refuse(self, reason: str, text: str) -> None:
        self.failures[reason] += 1
        self.last_refused = f"{reason}: {text}"

    def _tick(self) -> None:
        try:
            if self.altitude is None or self.altitude[1] == self.computed_for:
                return
            h, stamp, frame = self.altitude
            self.computed_for = stamp
            try:
                self.current = (self._analyze(self.system, h) if self.learned is None
                                else self._analyze_learned(h, *self.learned))
                self.computations += 1
                self.last_error = None
            except ParachuteError as err:
                self.failures[type(err).__name__] += 1
                self.last_error = f"analysis at {h:.1f} m failed: {err}"
                return
            self._publish("stability/", self.current, stamp, frame, self.spin_rate)
            self._publish("stability/ground/", self.ground, stamp, frame, 0.0)
        except Exception as err:  # never die in a timer
            self.failures[f"exception_{type(err).__name__}"] += 1
            self.last_error = f"{type(err).__name__}: {err}"
            log(self).error(f"stability update failed: {self.last_error}", throttle_duration_sec=5.0)

    def _publish(self, prefix: str, j: dict[str, Any], stamp: Any, frame: str, spin_rate: float) -> None:
        self.pub_margins[prefix].publish(stability_margins(j, stamp, frame, ground_level=prefix != PREFIXES[0],
                                                           spin_rate=spin_rate))
        self.pub_report[prefix].publish(String(data=json.dumps(j)))

    # ---- diagnostics -----------------------------------------------------------------------
    def _status_current(self) -> Status:
        st = margin_status(f"{self.get_name()}: pitch stability at the current altitude", self.current,
                           self._thresholds(), error=self.last_error)
        st.add("system", self.system.name)
        st.add("set", json.dumps(self.overrides))
        if self.speed is not None and self.current is not None and self.current["equilibrium"]["V0"]:
            st.add("estimated speed (m/s)", self.speed)
            st.add("estimated speed / V0", self.speed / self.current["equilibrium"]["V0"])
        st.add("computations", self.computations)
        if self.computations:
            st.add("compute time max (ms)", 1e3 * self.compute_time["max"])
        learned = (self.current or {}).get("learned_constants")
        st.add("learned constants", "none" if learned is None else json.dumps(learned["identified"]))
        for reason, n in sorted(self.failures.items()):
            st.add(f"failures.{reason}", n)
        if self.last_refused is not None:
            st.add("last refused estimate", self.last_refused)
        st.add("refused parameter changes", self._guard.refused)
        return st

    def _status_ground(self) -> Status:
        return margin_status(f"{self.get_name()}: pitch stability at ground level", self.ground,
                             self._thresholds())

    def _status_input(self) -> Status:
        name = f"{self.get_name()}: {self.monitor.topic.lstrip('/')} topic status"
        st = self.monitor.status(name, min_hz=0.0, max_hz=float("inf"),
                                 timeout_s=self.p.number("input_timeout_s"), expected=True)
        if st.level > 0:  # stale margins are a warning: the last result still stands
            st.level = 1
        return st

    # ---- parameters at runtime -----------------------------------------------------------
    def _candidate(self, changes: Mapping[str, Value]) -> Values:
        values = Values(self.p)
        values.update(changes)
        return values

    def _validate(self, changes: Mapping[str, Value]) -> None:
        values = self._candidate(changes)
        if values.number("thresholds.growth_rate_error_per_s") < values.number("thresholds.growth_rate_warn_per_s"):
            raise ConfigError("parameter 'thresholds.growth_rate_error_per_s': must be >= "
                              "thresholds.growth_rate_warn_per_s")
        system, _ = build_system(values)
        h = self.altitude[0] if self.altitude is not None else values.number("ground_altitude_m")
        try:
            analyze(system, altitude_m=h, pade_order=values.integer("pade_order"))
        except ParachuteError as err:
            raise ConfigError(f"the changed system cannot be analysed at {h:.1f} m: {err}") from err

    def _apply(self, changes: Mapping[str, Value]) -> None:
        self.p.update(changes)
        self.system, self.overrides = build_system(self.p)
        self.ground = self._analyze(self.system, self.p.number("ground_altitude_m"))
        self.computed_for = None  # recompute the current condition at the next tick
        if "rate_hz" in changes:
            self.timer = replace_timer(self, self.timer, 1.0 / self.p.number("rate_hz"), self._tick)
        if "diagnostics_period_s" in changes:
            self.diagnostics.set_period(self.p.number("diagnostics_period_s"))


def main(args: list[str] | None = None) -> int:
    use_installed_config()  # config from the ament index's share/parachute_ros, when indexed
    return run_node(StabilityMarginsNode, "stability_margins", args)


if __name__ == "__main__":
    sys.exit(main())
