"""``descent_estimator``: the live UKF (core.estimation) on ``imu/data`` and ``baro``.

Run: ``descent_estimator --ros-args --params-file config/estimator.yaml --params-file
config/estimator_node.yaml [-p use_sim_time:=true]`` (or ``python -m
parachute_ros.ros.descent_estimator``, or ``ros2 run parachute_ros descent_estimator``).

Callback = convert the message (:mod:`.conversions`) -> order the two inputs (``node.ordering``:
``arrival``, :mod:`.arrival`, IMU at once and a late barometer sample fused at the filter time; or
``stamp``, :mod:`.ordering`) -> ``DescentEstimator.process_imu/process_baro`` -> publish the
estimate stamped with the measurement's own header stamp (a late barometer sample fused at the
filter time: the stamp of the sample that set the filter time). Odometry with every estimate (or
at most ``node.output_rate_hz``); ``estimate`` (DescentEstimate) and ``/tf`` at most
``node.estimate_rate_hz``, markers at most ``node.marker_rate_hz`` (:mod:`.estimator_outputs`).
Nothing escapes a callback: a failure is logged, counted by reason and shown in ``/diagnostics``.
At the release of a still store the filter takes the sensor noise of the still stretch
(``still.calibrate``, core/estimation/still_calibration.py) except the noise parameters the user
gave (:func:`user_noise`); the outcome is logged and shown under ``calibration.*``.
Topics, services and parameters: msg_docs/topics.md.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401  (documented output type)
from parachute_ros_interfaces.srv import Reset
from rclpy.clock import ClockChange, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, Imu
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation3d.live import LiveEstimator3D
from parachute_ros.core.intake.arrival import ArrivalOrder, LateBaro
from parachute_ros.core.intake.batching import InputBatcher
from parachute_ros.core.intake.ordering import StampMerger
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import ImuSample
from parachute_ros.core.sensors.still_record import NOISE_KEYS
from parachute_ros.ros import conversions as cv
from parachute_ros.ros.diagnostics import DiagnosticsPublisher, Status, TopicMonitor
from parachute_ros.ros.estimator_outputs import EstimateOutputs
from parachute_ros.ros.estimator_params import ALL_SPECS, CORE_NAMES
from parachute_ros.ros.estimator_status import (
    FilterSnapshot,
    HealthTotals,
    StatusLimits,
    TopicLimits,
    filter_status,
    topic_status,
)
from parachute_ros.ros.guards import IntakeGuard
from parachute_ros.ros.params import Guard, ParameterError, ParameterNode, Value, Values, declare
from parachute_ros.ros.runtime import latched, log, qos, reliable, run_node, steady_clock
from parachute_ros.ros.share import use_installed_config
from parachute_ros.ros.stamp_lead import LeadGuard
from parachute_ros.ros.warm import WarmState, compiled_now, needs_compile, warm_up

# deep enough for the estimates of one callback (batching.py: up to 2 x MAX_TAKE samples at once)
OUTPUT_QOS = reliable(200)
READY_QOS = latched()  # ~/ready: a late subscriber gets the current value
FLUSH_PERIOD_S = 0.02  # wall s between releases of samples a silent input was holding


def user_noise(given: Mapping[str, Any]) -> set[str]:
    """The noise parameters the user gave at start: a value other than the default (the shipped
    config/estimator.yaml holds the defaults, so passing it gives none); the still stretch's
    calibration does not replace them."""
    defaults = {s.name: s.default for s in ALL_SPECS}
    return {k for k in NOISE_KEYS.values() if k in given and given[k] != defaults[k]}


class DescentEstimatorNode(ParameterNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("descent_estimator", **kwargs)
        values = declare(self, ALL_SPECS)
        self.p = Values(values)
        self.user_noise = user_noise(self.given_parameters)  # grows with runtime changes (_apply)
        self._calibration_seen: Any = None  # the estimator's calibration report last logged
        try:
            self.system = load_system(values.text("system"), overrides=values.strings("system_overrides"))
            self.cfg = EstimatorConfig.defaults().with_updates(
                {k: v for k, v in values.items() if k in CORE_NAMES})
            self.estimator = self._new_estimator()
        except ConfigError as err:
            raise ParameterError(str(err)) from err
        self.totals = HealthTotals()
        self.enabled = True
        self.node_rejections: dict[str, Counter[str]] = {"imu": Counter(), "baro": Counter()}
        self.window_counts: dict[str, Counter[str]] = {"imu": Counter(), "baro": Counter()}
        self.published = 0
        self.withheld_non_finite = 0
        self.last_estimate: Any = None
        self.last_reset: tuple[float, str] | None = None  # (wall s, human-readable text)
        self.latency = {"count": 0, "sum": 0.0, "max": 0.0}
        self.jumps = 0
        self.late_baro = LateBaro(values.number("node.late_baro_tolerance_s"))
        self._filter_stamp: Any = None  # header stamp of the sample that set the filter time
        self.lead = LeadGuard()
        self._guard = Guard(self, ALL_SPECS, self._validate, self._apply)

        # the inputs are subscribed once the compiled filter step is loaded (_go_ready)
        self.input_topics = {"imu": self.resolve_topic_name("imu/data"), "baro": self.resolve_topic_name("baro")}
        self.sub_imu: Any = None
        self.sub_baro: Any = None
        self.intake = IntakeGuard(  # loss, overload and frame checks (guards.py)
            self.input_topics, count_publishers=self.count_publishers,
            frame_id=lambda stream: self.p.text(f"node.{stream}_frame_id"),
            max_backlog_s=lambda: self.p.number("node.max_backlog_s"),
            rejections=self.node_rejections, window_counts=self.window_counts)
        self.batcher = InputBatcher({})  # batching.py; its subscriptions come with _go_ready
        self.outputs = EstimateOutputs(self, OUTPUT_QOS.depth)  # odometry, estimate, /tf, markers
        self.pub_odom = self.outputs.pub_odom
        self.create_service(Reset, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.monitors = {"imu": TopicMonitor(self.input_topics["imu"]),
                         "baro": TopicMonitor(self.input_topics["baro"]),
                         "output": TopicMonitor(self.pub_odom.topic_name)}
        self.merger = self._new_merger()
        self.create_timer(FLUSH_PERIOD_S, self._flush, clock=steady_clock())
        self._diag_prev: dict[str, Any] | None = None  # the health at the last filter status
        self.diagnostics = DiagnosticsPublisher(self, [
            (self._filter_status_name(), self._filter_status),
            *((self._topic_status_name(s), lambda s=s: self._topic_status(s)) for s in ("imu", "baro", "output")),
        ], period_s=values.number("node.diagnostics_period_s"), on_publish=self._end_window)
        threshold = Duration(nanoseconds=-int(values.number("node.time_jump_threshold_s") * 1e9))
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=threshold, on_clock_change=True),
            post_callback=self._on_jump)
        log(self).info(
            f"system {self.system.name!r}, mode {self.cfg.mode!r}, {self.p.text('node.model')} filter; inputs "
            f"{self.input_topics['imu']}, {self.input_topics['baro']}; outputs under "
            f"{self.pub_odom.topic_name.rsplit('/', 1)[0]}/")
        # the compiled filter step loaded now (with a cold numba cache it compiles: 30-90 s), not
        # on the first sample; the inputs are subscribed and ~/ready turns true only after it, so
        # that no sample waits through it. In a daemon thread, so that the executor spins
        # meanwhile (diagnostics) and Ctrl-C stops the node at once: a compile in the main thread
        # holds the interrupt until llvmlite returns.
        self.pub_ready = self.create_publisher(Bool, "~/ready", READY_QOS)
        self.ready = False
        self.warm = WarmState(compile_expected=needs_compile(self.p.text("node.model")))
        self._publish_ready()
        if self.warm.compile_expected:
            log(self).warning("numba's cache holds no compiled filter step for these sources: compiling it now "
                              "(30-90 s; `parachute-ros warmup` does it once after installing); the inputs are "
                              "subscribed when it is done")
        threading.Thread(target=self._warm, name="filter-warm-up", daemon=True).start()

    # ---- helpers ---------------------------------------------------------------------------
    def _new_estimator(self) -> DescentEstimator | LiveEstimator3D:
        """The filter of ``node.model`` (ConfigError: a configuration it cannot run)."""
        if self.p.text("node.model") == "spatial":
            return LiveEstimator3D(self.system, self.cfg, user_noise=self.user_noise)
        return DescentEstimator(self.system, self.cfg, user_noise=self.user_noise)

    @property
    def expected(self) -> dict[str, bool]:
        mode = self.cfg.mode
        return {"imu": mode in ("imu_baro", "imu_only"), "baro": mode in ("imu_baro", "baro_only")}

    def _new_merger(self) -> StampMerger | ArrivalOrder:
        silent = self.p.number("node.ordering_silence_s")
        if self.p.text("node.ordering") == "arrival":
            return ArrivalOrder(use_imu=self.expected["imu"], silent_s=silent, flush_period_s=FLUSH_PERIOD_S)
        streams = [s for s in ("imu", "baro") if self.expected[s]]
        return StampMerger(streams, silent_s=silent)

    # ---- diagnostics: the node's figures as typed snapshots (estimator_status.py) -------------
    def _filter_status_name(self) -> str:
        return f"{self.get_name()}: Filter diagnostic updater"

    def _topic_status_name(self, stream: str) -> str:
        return f"{self.get_name()}: {self.monitors[stream].topic.lstrip('/')} topic status"

    def filter_snapshot(self) -> FilterSnapshot:
        """Everything the filter status shows, now (starts a new intake period)."""
        p, wall = self.p, time.monotonic()
        used = [k for k, on in self.expected.items() if on]
        silent: dict[str, tuple[str, float]] = {}
        if self.enabled and self.estimator.initialized:
            for stream in used:
                silence = self.monitors[stream].silence_s(wall)
                if silence is not None and silence > p.number(f"node.{stream}_timeout_s"):
                    silent[stream] = (self.monitors[stream].topic, silence)
        intake = self.intake.snapshot(max_backlog_s=p.number("node.max_backlog_s"), held_now=len(self.merger),
                                      ordering_restarts=getattr(self.merger, "restarts", 0), silent=silent,
                                      all_silent=bool(silent) and len(silent) == len(used))
        return FilterSnapshot(
            name=self._filter_status_name(), now=wall, health=self.totals.merged(self.estimator.health()),
            ready=self.ready, warm=self.warm, enabled=self.enabled, mode=self.cfg.mode, system=self.system.name,
            expects_baro=self.expected["baro"],
            inputs_received=any(m.count for k, m in self.monitors.items() if k != "output"),
            node_rejections=self.node_rejections, window_counts=self.window_counts, last_reset=self.last_reset,
            period_s=self.diagnostics.timer.timer_period_ns * 1e-9, jumps=self.jumps, published=self.published,
            withheld_non_finite=self.withheld_non_finite, latency=self.latency, ordering=p.text("node.ordering"),
            late_baro_fused=self.late_baro.fused, late_baro_worst_s=self.late_baro.worst_s,
            batch_max=self.batcher.batch_max, pending=len(self.batcher), held_max=self.merger.held_max,
            forced=self.merger.forced, passed_late=self.merger.passed_late,
            refused_parameter_changes=self._guard.refused, last_refusal=self._guard.last_refusal or "",
            last_estimate=self.last_estimate, intake=intake,
            limits=StatusLimits(reset_report_s=p.number("node.reset_report_s"),
                                nis_min_samples=p.integer("node.nis_min_samples"),
                                nis_mean_warn_ratio=p.number("node.nis_mean_warn_ratio"),
                                rejection_warn_fraction=p.number("node.rejection_warn_fraction")))

    def _filter_status(self) -> Status:
        snap = self.filter_snapshot()
        status, self.last_reset = filter_status(snap, self._diag_prev)
        self._diag_prev = snap.health
        return status

    def _topic_status(self, stream: str) -> Status:
        p = self.p
        if stream == "output":
            limits = TopicLimits(min_hz=0.0, max_hz=math.inf, timeout_s=max(
                p.number("node.imu_timeout_s"), p.number("node.baro_timeout_s")),
                expected=any(m.count for k, m in self.monitors.items() if k != "output"))
        else:
            limits = TopicLimits(min_hz=p.number(f"node.{stream}_min_rate_hz"),
                                 max_hz=p.number(f"node.{stream}_max_rate_hz"),
                                 timeout_s=p.number(f"node.{stream}_timeout_s"), expected=self.expected[stream])
        return topic_status(self._topic_status_name(stream), self.monitors[stream], limits,
                            self.get_clock().now().nanoseconds * 1e-9)

    def _note_reset(self, reason: str, text: str) -> None:
        self.last_reset = (time.monotonic(), text)
        log(self).warning(f"filter reset ({reason}): {text}")

    def _restart_filter(self, reason: str, text: str) -> None:
        """Reset in place, drop held samples (their order is no longer meaningful)."""
        self.estimator.reset(reason)
        self.merger.clear()
        self.late_baro.clear()
        self.lead.clear()
        self.outputs.clear()
        for m in self.monitors.values():
            m.clear_window()
        self._note_reset(reason, text)

    def _warm(self) -> None:
        try:
            seconds, _ = warm_up(self.system, self.cfg, model=self.p.text("node.model"))
        except Exception as err:  # the node still works; the first sample then loads it
            self.warm.finish(error=f"{type(err).__name__}: {err}")
            self._warm_log("error", f"warm-up failed: {self.warm.error}")
        else:
            self.warm.finish(seconds=seconds, compiled=compiled_now(self.p.text("node.model")))
            self._warm_log("info", f"filter warmed up in {seconds:.2f} s"
                           + (" (compiled: the numba cache was cold)" if self.warm.compiled else ""))

    def _publish_ready(self) -> None:
        msg = Bool()
        msg.data = self.ready
        self.pub_ready.publish(msg)

    def _go_ready(self) -> None:
        """Subscribe to the inputs and announce readiness (executor thread, after the warm-up)."""
        depth = self.p.integer("node.input_queue_depth")
        sensor_qos = qos(depth=depth, reliability=qos_profile_sensor_data.reliability,
                         history=qos_profile_sensor_data.history, durability=qos_profile_sensor_data.durability)
        self.sub_imu = self.create_subscription(Imu, "imu/data", self._on_imu, sensor_qos)  # type: ignore[arg-type]
        self.sub_baro = self.create_subscription(FluidPressure, "baro", self._on_baro, sensor_qos)  # type: ignore[arg-type]
        self.batcher = InputBatcher({"imu": self.sub_imu, "baro": self.sub_baro})
        self.ready = True
        self._publish_ready()
        log(self).info(f"ready: subscribed to {self.sub_imu.topic_name} and {self.sub_baro.topic_name}")

    def _warm_log(self, level: str, text: str) -> None:
        with contextlib.suppress(Exception):  # the node may be shut down by the time a cold compile ends
            getattr(log(self), level)(text)

    # ---- callbacks -------------------------------------------------------------------------
    def _on_imu(self, msg: Imu, info: Any) -> None:  # two arguments: rclpy passes the rmw message info
        for stream, m, i in self.batcher.take("imu", msg, info):
            self._on_message(stream, m, i)

    def _on_baro(self, msg: FluidPressure, info: Any) -> None:
        for stream, m, i in self.batcher.take("baro", msg, info):
            self._on_message(stream, m, i)

    def _on_message(self, stream: str, msg: Any, info: Any = None) -> None:
        recv = time.monotonic()
        try:
            self.window_counts[stream]["received"] += 1
            if (refused := self.intake.admit(stream, msg, info)) is not None:
                raise cv.MessageRejectedError(refused)
            sample = cv.imu_sample(msg) if stream == "imu" else cv.baro_sample(msg)
            self.monitors[stream].tick(sample.t, recv)
            future = self.p.number("node.max_future_s")
            if future > 0.0:
                now_ns = self.get_clock().now().nanoseconds
                if now_ns > 0 and sample.t - now_ns * 1e-9 > future:
                    raise cv.MessageRejectedError("stamp_in_future")
            if not self.enabled:
                self._count(stream, "disabled")
                return
            est, intake = self.estimator, self.intake.streams[stream]
            if self.expected[stream] and not self.lead.admit(stream, sample.t, est.t, est.initialized,
                                                             dropped=intake.lost + intake.shed):
                raise cv.MessageRejectedError("stamp_jump_ahead")  # a lone wild stamp (stamp_lead.py)
            if not self.expected[stream]:  # counted by the estimator as rejected ("mode")
                self._process([(stream, sample, msg.header.stamp, recv)])
                return
            ready = self.merger.push(stream, sample.t, (stream, sample, msg.header.stamp, recv), recv)
            self._process(ready)
        except cv.MessageRejectedError as r:
            self._count(stream, r.reason)
        except Exception as err:  # never die on a message
            self._count(stream, f"exception_{type(err).__name__}")
            log(self).error(f"{stream} callback failed: {type(err).__name__}: {err}",
                                    throttle_duration_sec=5.0)

    def _count(self, stream: str, reason: str) -> None:
        self.node_rejections[stream][reason] += 1
        self.window_counts[stream]["rejected_by_node"] += 1

    def _flush(self) -> None:
        try:
            if not self.ready and self.warm.done.is_set():
                self._go_ready()
            if len(self.batcher):
                for stream, m, i in self.batcher.poll():
                    self._on_message(stream, m, i)
            self._process(self.merger.flush())
        except Exception as err:
            log(self).error(f"flush failed: {type(err).__name__}: {err}",
                                    throttle_duration_sec=5.0)

    def _process(self, ready: list[tuple[str, Any, Any, float]]) -> None:
        est_ = self.estimator
        arrival = isinstance(self.merger, ArrivalOrder)
        for stream, sample, stamp, recv in ready:
            try:
                if isinstance(sample, ImuSample):
                    est = est_.process_imu(sample)
                else:
                    if arrival:
                        t = self.late_baro.stamp_for(sample.t, est_.t, est_.initialized)
                        if t != sample.t:  # late: fused at the filter time, published with its stamp
                            sample, stamp = replace(sample, t=t), self._filter_stamp
                    est = est_.process_baro(sample)
                if est_.t == sample.t:
                    self._filter_stamp = stamp
                if est is not None:
                    self._publish(est, stamp, recv)
                if est_.calibration is not self._calibration_seen:
                    self._log_calibration(est_.calibration)
            except Exception as err:
                self._count(stream, f"exception_{type(err).__name__}")
                log(self).error(f"processing a {stream} sample failed: "
                                        f"{type(err).__name__}: {err}", throttle_duration_sec=5.0)

    def _log_calibration(self, report: dict[str, Any]) -> None:
        """One log line per calibration outcome (the first report, waiting or off, is not logged)."""
        first = self._calibration_seen is None
        self._calibration_seen = report
        if first and report.get("status") in ("waiting", "off"):
            return
        text = f"still-stretch calibration {report.get('status')}: {report.get('text')}"
        if report.get("status") == "not_applied":
            log(self).warning(text)
        else:
            log(self).info(text)

    def _publish(self, est: Any, stamp: Any, recv: float) -> None:
        if not cv.estimate_is_finite(est):
            self.withheld_non_finite += 1
            return
        if not self.outputs.publish(est, stamp):  # over node.output_rate_hz
            return
        self.last_estimate = est
        self.published += 1
        self.monitors["output"].tick(est.t)
        dt = time.monotonic() - recv
        lat = self.latency
        lat["count"] += 1
        lat["sum"] += dt
        lat["max"] = max(lat["max"], dt)

    def _end_window(self, _statuses: Any) -> None:
        for c in self.window_counts.values():
            c.clear()

    def _on_jump(self, jump: TimeJump) -> None:
        try:
            if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED, ClockChange.ROS_TIME_DEACTIVATED):
                log(self).info(f"clock change: {jump.clock_change.name}")
                return
            delta = jump.delta.nanoseconds * 1e-9
            self.jumps += 1
            self._restart_filter("time_jump", f"clock jumped back {-delta:.3f} s (bag looped or "
                                              "restarted?)")
        except Exception as err:
            log(self).error(f"time-jump handling failed: {type(err).__name__}: {err}")

    def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        try:
            why = str(request.reason).strip()
            self._restart_filter("service", "reset requested on ~/reset" + (f": {why}" if why else ""))
            response.success = True
            response.message = "filter reset; it re-initialises from the next samples"
        except Exception as err:
            response.success, response.message = False, f"reset failed: {type(err).__name__}: {err}"
        return response

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        try:
            was = self.enabled
            self.enabled = bool(request.data)
            if was and not self.enabled:
                self.merger.clear()
            response.success = True
            response.message = ("estimator enabled" if self.enabled else
                                "estimator disabled: samples are counted and dropped")
            log(self).info(response.message)
        except Exception as err:
            response.success, response.message = False, f"{type(err).__name__}: {err}"
        return response

    # ---- parameters at runtime -----------------------------------------------------------
    def _validate(self, changes: Mapping[str, Value]) -> None:
        core = {k: v for k, v in changes.items() if k in CORE_NAMES}
        if core:
            cfg = self.cfg.with_updates(core)
            if self.p.text("node.model") == "spatial" and cfg.mode != "imu_baro":
                raise ConfigError(f"mode: the spatial filter fuses the IMU and the barometer (imu_baro), "
                                  f"got {cfg.mode!r}")

    def _apply(self, changes: Mapping[str, Value]) -> None:
        self.p.update(changes)
        core = {k: v for k, v in changes.items() if k in CORE_NAMES}
        self.user_noise |= set(NOISE_KEYS.values()) & set(core)  # set at runtime: the user's
        if core:
            self.totals.retire(self.estimator.health())
            self.cfg = self.cfg.with_updates(core)
            self.estimator = self._new_estimator()
            warm_up(self.system, self.cfg, model=self.p.text("node.model"))
            self.merger = self._new_merger()
            self.late_baro.clear()
            self.lead.clear()
            self.outputs.clear()
            self.totals.note_reset("parameters_changed")
            self._note_reset("parameters_changed", "estimator restarted with " + ", ".join(
                f"{k}={v!r}" for k, v in core.items()))
        if "node.diagnostics_period_s" in changes:
            self.diagnostics.set_period(self.p.number("node.diagnostics_period_s"))
        if "node.ordering_silence_s" in changes:
            self.merger.silent_s = self.p.number("node.ordering_silence_s")
        if "node.late_baro_tolerance_s" in changes:
            self.late_baro.tolerance_s = self.p.number("node.late_baro_tolerance_s")


def main(args: list[str] | None = None) -> int:
    use_installed_config()  # config from the ament index's share/parachute_ros, when indexed
    return run_node(DescentEstimatorNode, "descent_estimator", args)


if __name__ == "__main__":
    sys.exit(main())
