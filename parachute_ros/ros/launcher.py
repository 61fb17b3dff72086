"""Start the pipeline as processes: both nodes, optionally a recorder and a bag player.

:class:`Pipeline` is what ``parachute-ros up`` and ``parachute-ros demo`` run (``launch`` is not
available as a wheel). Order: the two nodes, then the recorder, then -- once the ROS graph shows
the nodes' subscriptions and the recorder's, and ``descent_estimator`` says it is ready on its
latched ``~/ready`` topic (it subscribes to its inputs only after its compiled filter step is
loaded: a second or so; 30-90 s when numba's cache is cold) -- the player. With ``foxglove`` the dashboard node
(:mod:`.foxglove_server`) starts with the nodes. Shutdown (end of the bag, Ctrl-C, SIGTERM, or a
node dying): the player first, then the nodes, the recorder and the dashboard last so that they
keep everything the nodes published; each gets SIGINT, then SIGTERM after ``grace_s``, then SIGKILL.
Children run in their own sessions (so a terminal's Ctrl-C reaches only the launcher, which
orders the shutdown); their output is forwarded line by line with a ``[name]`` prefix.
"""

from __future__ import annotations

import importlib.util
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.paths import config_dir
from parachute_ros.ros import live_status
from parachute_ros.ros.children import Child
from parachute_ros.ros.coverage import (
    INPUT_TYPES,
    Coverage,
    coverage,
    node_counts,
    played_stamps,
    recorded_estimate_stamps,
)
from parachute_ros.ros.live_status import StatusLine
from parachute_ros.ros.probe import Probe

READY_TOPIC = "/descent_estimator/ready"  # std_msgs/Bool, latched: true once it subscribed to its inputs
# every output topic of the two nodes and its message type (the recorder subscribes without discovery)
OUTPUT_TYPES = {
    "/estimate/odometry": "nav_msgs/msg/Odometry",
    "/estimate": "parachute_ros_interfaces/msg/DescentEstimate",
    "/estimate/markers": "visualization_msgs/msg/MarkerArray",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/stability/margins": "parachute_ros_interfaces/msg/StabilityMargins",
    "/stability/report": "std_msgs/msg/String",
    "/stability/ground/margins": "parachute_ros_interfaces/msg/StabilityMargins",
    "/stability/ground/report": "std_msgs/msg/String",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
OUTPUT_TOPICS = tuple(OUTPUT_TYPES)


def output_types() -> dict[str, str]:
    """Message type of every output topic (lets the recorder subscribe without discovery); /tf
    only when tf2_msgs is installed (the node publishes no transform without it)."""
    return {t: m for t, m in OUTPUT_TYPES.items()
            if importlib.util.find_spec(m.split("/", 1)[0]) is not None}


@dataclass(kw_only=True)
class PipelineOptions:
    bag: str | None = None
    rate: float = 1.0
    duration: float | None = None  # s of bag time to play (None: all)
    loop: bool = False
    record: str | None = None
    play_topics: Sequence[str] = ("/imu/data", "/baro")  # the nodes' inputs (truth stays in the bag)
    record_extra: Sequence[str] = ()  # more topics to record
    force: bool = False
    system: str | None = None  # overrides the system of both parameter files
    model: str | None = None  # overrides the estimator's node.model (pitch_plane | spatial)
    estimator_params: Sequence[str] = field(default_factory=lambda: [
        str(config_dir() / "estimator.yaml"), str(config_dir() / "estimator_node.yaml")])
    stability_params: Sequence[str] = field(default_factory=lambda: [str(config_dir() / "stability.yaml")])
    sim_time: bool | None = None  # default: True with a bag
    ready_timeout_s: float = 20.0  # for the processes to appear in the graph
    warm_timeout_s: float = 300.0  # for descent_estimator to be ready once it is up (a cold compile)
    settle_s: float = 1.0  # after the graph is ready, before the player starts (DDS matching)
    drain_s: float = 1.5  # after the player finished: no estimate for this long ends the run
    drain_max_s: float = 60.0  # ... or this long at most
    grace_s: float = 5.0
    quiet: bool = False
    foxglove: int | None = None  # serve the live Foxglove dashboard on this port (foxglove_server)
    status: bool | None = None  # the one-line live status (live_status.py); None: when out is a terminal
    status_period_s: float = 1.0


def _ros_args(params: Sequence[str], *, sim_time: bool, system: str | None, **values: str | None) -> list[str]:
    """``--ros-args`` with the parameter files, ``use_sim_time``, ``system`` and ``values``
    (parameter name -> value; None: not given)."""
    args = ["--ros-args"]
    for p in params:
        if not Path(p).is_file():
            raise ConfigError(f"parameters file {p!r} does not exist")
        args += ["--params-file", p]
    args += ["-p", f"use_sim_time:={'true' if sim_time else 'false'}"]
    if system is not None:
        args += ["-p", f"system:={system}"]
    for name, value in values.items():
        if value is not None:
            args += ["-p", f"{name}:={value}"]
    return args


class Pipeline:
    def __init__(self, options: PipelineOptions, *, out: TextIO | None = None) -> None:
        self.o = options
        self.out = out or sys.stderr
        tty = bool(getattr(self.out, "isatty", lambda: False)())
        self.status = StatusLine(self.out, enabled=tty if options.status is None else options.status)
        self._next_status = 0.0  # monotonic s of the next redraw
        self.children: dict[str, Child] = {}
        self.exit_codes: dict[str, int] = {}
        self.estimates_seen = 0  # estimate/odometry messages the launcher's probe received
        self.estimate_stamps: list[int] = []  # their header stamps (ns)
        self.ready_after_s: float | None = None  # from the start of the probe to a ready pipeline
        self._stop = threading.Event()
        self.interrupted = False  # stopped by Ctrl-C / SIGTERM / request_stop, not by the end of the bag

    def request_stop(self) -> None:
        self._stop.set()

    def _start(self, name: str, argv: list[str]) -> Child:
        child = Child(name, argv, self.status, quiet=self.o.quiet)
        self.children[name] = child
        return child

    def _say(self, text: str) -> None:
        self.status.print_line(f"[up] {text}")

    def _draw_status(self, probe: Probe) -> None:
        now = time.monotonic()
        if self.status.enabled and now >= self._next_status:
            self._next_status = now + self.o.status_period_s
            self.status.draw(live_status.line(probe.figures, probe.figures.estimates_per_s(now, probe.count)))

    def _wait_ready(self, probe: Probe) -> None:
        """Until descent_estimator says it is ready and the graph shows the nodes' inputs and outputs
        (and the recorder's subscription)."""
        t0 = time.monotonic()
        deadline = t0 + self.o.ready_timeout_s
        told = False
        while time.monotonic() < deadline and not self._stop.is_set():
            warming = probe.ready.get(READY_TOPIC) is False
            if warming:  # up, loading or compiling its filter step: worth waiting longer
                deadline = max(deadline, t0 + self.o.warm_timeout_s)
                if not told and time.monotonic() - t0 > 10.0:
                    self._say("descent_estimator is not ready yet: it loads its compiled filter step (30-90 s "
                              "when numba's cache is cold: run `parachute-ros warmup` once after installing)")
                    told = True
            ok = (probe.ready.get(READY_TOPIC) is True
                  and probe.subscribers("/imu/data") >= 1 and probe.subscribers("/baro") >= 1
                  and probe.subscribers("/estimate") >= 1 and probe.publishers("/stability/report") >= 1)
            if self.o.record:
                ok = ok and probe.subscribers("/estimate/odometry") >= 2  # the probe's and the recorder's
            if ok:
                self.ready_after_s = time.monotonic() - t0
                return
            for name, child in self.children.items():
                if not child.running():
                    raise ConfigError(f"{name} exited with status {child.proc.returncode} during start-up")
            time.sleep(0.1)
        if not self._stop.is_set():
            raise ConfigError(f"the pipeline was not ready after {time.monotonic() - t0:.0f} s ("
                              + ("descent_estimator still warming up" if probe.ready.get(READY_TOPIC) is False
                                 else "not all processes in the ROS graph") + ")")

    def _drain(self, probe: Probe) -> None:
        """After the bag: until no estimate was published for ``drain_s`` (the queues are empty)."""
        deadline = time.monotonic() + self.o.drain_max_s
        while not self._stop.is_set() and time.monotonic() < deadline:
            if probe.idle_for() >= self.o.drain_s:
                return
            self._stop.wait(0.1)

    def run(self) -> int:
        o = self.o
        sim_time = bool(o.bag) if o.sim_time is None else o.sim_time
        py = [sys.executable, "-m"]
        old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        for s in old:
            signal.signal(s, lambda *_: self.request_stop())
        probe: Probe | None = None
        try:
            self._start("descent_estimator", [*py, "parachute_ros.ros.descent_estimator",
                                              *_ros_args(o.estimator_params, sim_time=sim_time, system=o.system,
                                                         **{"node.model": o.model})])
            self._start("stability_margins", [*py, "parachute_ros.ros.stability_margins",
                                              *_ros_args(o.stability_params, sim_time=sim_time, system=o.system)])
            if o.record:
                # types come from graph discovery: the nodes' publishers exist before the bag plays
                # (``--types a:=b`` would be parsed by rcl as remapping rules)
                topics = [*output_types(), *o.record_extra]
                self._start("record", [*py, "parachute_ros.cli.main", "record", "--out", o.record, "--topics",
                                       *topics, *(["--use-sim-time"] if sim_time else []),
                                       *(["--force"] if o.force else []), "--quiet"])
            if o.foxglove is not None:
                self._start("foxglove", [*py, "parachute_ros.ros.foxglove_server", "--ros-args",
                                         "-p", f"port:={o.foxglove}"])
            probe = Probe(ready_topics=(READY_TOPIC,), status=self.status.enabled)
            self._wait_ready(probe)
            if o.bag and not self._stop.is_set():
                from parachute_ros.bag.reader import bag_topics

                present = bag_topics(o.bag)
                topics = [t for t in o.play_topics if t in present]
                if not topics:
                    raise ConfigError(f"bag {o.bag!r} has none of the input topics {list(o.play_topics)}; "
                                      f"it has {sorted(present)}")
                self._stop.wait(o.settle_s)
                self._start("play", [*py, "parachute_ros.cli.main", "play", o.bag, "--rate", repr(o.rate),
                                     "--topics", *topics, *(["--loop"] if o.loop else []),
                                     *(["--duration", repr(o.duration)] if o.duration is not None else []),
                                     "--wait-for-subscribers", "10", *(["--quiet"] if o.quiet else [])])
            self._say("running; Ctrl-C stops everything")
            while not self._stop.is_set():
                if "play" in self.children and not self.children["play"].running():
                    self._drain(probe)
                    break
                dead = [n for n, c in self.children.items() if n != "play" and not c.running()]
                if dead:
                    self._say(f"{dead[0]} exited with status {self.children[dead[0]].proc.returncode}; stopping")
                    break
                self._draw_status(probe)
                self._stop.wait(0.1)
        finally:
            self.interrupted = self._stop.is_set()
            self.status.clear()
            self.shutdown()
            if probe is not None:
                self.estimates_seen = probe.count
                self.estimate_stamps = list(probe.stamps)
                probe.close()
            for s, handler in old.items():
                signal.signal(s, handler)
        bad = {n: c for n, c in self.exit_codes.items() if c not in (0, 130, -signal.SIGINT)}
        return 1 if bad else 0

    def coverage(self) -> Coverage | None:
        """Played samples that yielded an estimate (:mod:`.coverage`), after a complete replay of a
        bag (not looped, not interrupted): the estimates the launcher's probe received and, when
        recorded, those in the recording (either may miss some on an overloaded machine)."""
        o = self.o
        if not o.bag or o.loop or self.interrupted or "play" not in self.children:
            return None
        played = played_stamps(o.bag, [t for t in o.play_topics if t in INPUT_TYPES], duration_s=o.duration)
        rec = Path(o.record) if o.record else None
        if rec is not None and (rec / "metadata.yaml").is_file():
            recorded = recorded_estimate_stamps(rec)
            return coverage(played, np.union1d(recorded, np.asarray(self.estimate_stamps, dtype=np.int64)),
                            node=node_counts(rec), recorded=int(recorded.size))
        return coverage(played, self.estimate_stamps)

    def shutdown(self) -> None:
        """Player, then both nodes (together), then the recorder."""
        for group in (("play",), ("descent_estimator", "stability_margins"), ("record", "foxglove")):
            children = {n: self.children[n] for n in group if n in self.children and n not in self.exit_codes}
            for child in children.values():
                if child.running():
                    child.proc.send_signal(signal.SIGINT)
            for name, child in children.items():
                self.exit_codes[name] = child.stop(self.o.grace_s, interrupted=True)
        if self.exit_codes:
            self._say("stopped: " + ", ".join(f"{n} (exit {c})" for n, c in self.exit_codes.items()))
