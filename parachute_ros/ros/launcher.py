"""Start the pipeline as processes: both nodes, optionally a recorder and a bag player.

:class:`Pipeline` is what ``parachute-ros up`` and ``parachute-ros demo`` run (``launch`` is not
available as a wheel). Order: the two nodes, then the recorder, then -- once the ROS graph shows
the nodes' subscriptions and the recorder's -- the player. Shutdown (end of the bag, Ctrl-C,
SIGTERM, or a node dying): the player first, then the nodes, the recorder last so that it keeps
everything the nodes published; each gets SIGINT, then SIGTERM after ``grace_s``, then SIGKILL.
Children run in their own sessions (so a terminal's Ctrl-C reaches only the launcher, which
orders the shutdown); their output is forwarded line by line with a ``[name]`` prefix.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.paths import config_dir

from .probe import Probe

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
    loop: bool = False
    record: str | None = None
    play_topics: Sequence[str] = ("/imu/data", "/baro")  # the nodes' inputs (truth stays in the bag)
    record_extra: Sequence[str] = ()  # more topics to record
    force: bool = False
    system: str | None = None  # overrides the system of both parameter files
    estimator_params: Sequence[str] = field(default_factory=lambda: [
        str(config_dir() / "estimator.yaml"), str(config_dir() / "estimator_node.yaml")])
    stability_params: Sequence[str] = field(default_factory=lambda: [str(config_dir() / "stability.yaml")])
    sim_time: bool | None = None  # default: True with a bag
    ready_timeout_s: float = 20.0
    settle_s: float = 1.0  # after the graph is ready, before the player starts (DDS matching)
    drain_s: float = 1.5  # after the player finished: no estimate for this long ends the run
    drain_max_s: float = 60.0  # ... or this long at most
    grace_s: float = 5.0
    quiet: bool = False


class Child:
    def __init__(self, name: str, argv: list[str], out: TextIO, *, quiet: bool) -> None:
        self.name = name
        self.argv = argv
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     bufsize=1, start_new_session=True, env=os.environ.copy())
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._pump, args=(out, quiet), daemon=True)
        self._thread.start()

    def _pump(self, out: TextIO, quiet: bool) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            if not quiet or "error" in line.lower():
                print(f"[{self.name}] {line.rstrip()}", file=out, flush=True)

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, grace_s: float, *, interrupted: bool = False) -> int:
        """SIGINT (unless ``interrupted``: already sent; a second one would hit the default
        handler during the child's shutdown), then SIGTERM after ``grace_s``, then SIGKILL;
        returns the exit status."""
        for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            try:
                if not (interrupted and sig == signal.SIGINT):
                    self.proc.send_signal(sig)
                self.proc.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                continue
            except ProcessLookupError:
                break
        code = self.proc.wait()
        self._thread.join(timeout=2.0)
        return code


def _ros_args(params: Sequence[str], *, sim_time: bool, system: str | None) -> list[str]:
    args = ["--ros-args"]
    for p in params:
        if not Path(p).is_file():
            raise ConfigError(f"parameters file {p!r} does not exist")
        args += ["--params-file", p]
    args += ["-p", f"use_sim_time:={'true' if sim_time else 'false'}"]
    if system is not None:
        args += ["-p", f"system:={system}"]
    return args


class Pipeline:
    def __init__(self, options: PipelineOptions, *, out: TextIO | None = None) -> None:
        self.o = options
        self.out = out or sys.stderr
        self.children: dict[str, Child] = {}
        self.exit_codes: dict[str, int] = {}
        self.estimates_seen = 0  # estimate/odometry messages the launcher's probe received
        self._stop = threading.Event()

    def request_stop(self) -> None:
        self._stop.set()

    def _start(self, name: str, argv: list[str]) -> Child:
        child = Child(name, argv, self.out, quiet=self.o.quiet)
        self.children[name] = child
        return child

    def _say(self, text: str) -> None:
        print(f"[up] {text}", file=self.out, flush=True)

    def _wait_ready(self, probe: Probe) -> None:
        """Until the graph shows the nodes' inputs and outputs (and the recorder's subscription)."""
        deadline = time.monotonic() + self.o.ready_timeout_s
        while time.monotonic() < deadline and not self._stop.is_set():
            ok = (probe.subscribers("/imu/data") >= 1 and probe.subscribers("/baro") >= 1
                  and probe.subscribers("/estimate") >= 1 and probe.publishers("/stability/report") >= 1)
            if self.o.record:
                ok = ok and probe.subscribers("/estimate/odometry") >= 2  # the probe's and the recorder's
            if ok:
                return
            for name, child in self.children.items():
                if not child.running():
                    raise ConfigError(f"{name} exited with status {child.proc.returncode} during start-up")
            time.sleep(0.1)
        if not self._stop.is_set():
            raise ConfigError(f"the pipeline was not ready after {self.o.ready_timeout_s:g} s")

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
                                              *_ros_args(o.estimator_params, sim_time=sim_time, system=o.system)])
            self._start("stability_margins", [*py, "parachute_ros.ros.stability_margins",
                                              *_ros_args(o.stability_params, sim_time=sim_time, system=o.system)])
            if o.record:
                # types come from graph discovery: the nodes' publishers exist before the bag plays
                # (``--types a:=b`` would be parsed by rcl as remapping rules)
                topics = [*output_types(), *o.record_extra]
                self._start("record", [*py, "parachute_ros.cli.main", "record", "--out", o.record, "--topics",
                                       *topics, *(["--use-sim-time"] if sim_time else []),
                                       *(["--force"] if o.force else []), "--quiet"])
            probe = Probe()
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
                self._stop.wait(0.1)
        finally:
            self.shutdown()
            if probe is not None:
                self.estimates_seen = probe.count
                probe.close()
            for s, handler in old.items():
                signal.signal(s, handler)
        bad = {n: c for n, c in self.exit_codes.items() if c not in (0, 130, -signal.SIGINT)}
        return 1 if bad else 0

    def shutdown(self) -> None:
        """Player, then both nodes (together), then the recorder."""
        for group in (("play",), ("descent_estimator", "stability_margins"), ("record",)):
            children = {n: self.children[n] for n in group if n in self.children and n not in self.exit_codes}
            for child in children.values():
                if child.running():
                    child.proc.send_signal(signal.SIGINT)
            for name, child in children.items():
                self.exit_codes[name] = child.stop(self.o.grace_s, interrupted=True)
        if self.exit_codes:
            self._say("stopped: " + ", ".join(f"{n} (exit {c})" for n, c in self.exit_codes.items()))
