"""Coverage of a replay: how many of the played input samples yielded an estimate.

``descent_estimator`` publishes one ``estimate/odometry`` message per fused sample, stamped with
that sample's header stamp (msg_docs/topics.md). A played input sample therefore *yielded an
estimate* when an estimate carries its stamp; every other one was lost somewhere (overwritten in a
queue, shed under overload, refused, before the filter's initialisation, or cut off at shutdown).
A late barometer sample fused at the filter time carries the stamp of the sample that set the
filter time, so it counts as not covered: the figure is a lower bound for the barometer.

No rclpy: stamps come from the bag (rosbags) and from the estimates the launcher's probe
received and the recording's ``/estimate/odometry``. ``parachute-ros up --bag`` and
``parachute-ros demo`` print :meth:`Coverage.lines` and fail when more than
:data:`MAX_LOST_FRACTION` of the played samples yielded no estimate.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.messages import deserialize
from parachute_ros.bag.reader import read_raw

MAX_LOST_FRACTION = 0.01  # a replay that loses more than this fraction of its samples fails
INPUT_TYPES = {"/imu/data": "sensor_msgs/msg/Imu", "/baro": "sensor_msgs/msg/FluidPressure"}
ODOMETRY = "/estimate/odometry"
FILTER_STATUS = "descent_estimator: Filter diagnostic updater"
NODE_KEYS = ("node_rejected.imu.lost_before_node", "intake.imu.overload_shed", "node_rejected.baro.lost_before_node",
             "samples.imu", "samples.baro", "published estimates")


def header_stamps(datas: Iterable[bytes]) -> NDArray[np.int64]:
    """Header stamps (ns) of CDR messages that begin with a std_msgs/Header (little-endian CDR:
    4 bytes of encapsulation, int32 sec, uint32 nanosec)."""
    return np.array([int.from_bytes(d[4:8], "little", signed=True) * 1_000_000_000
                     + int.from_bytes(d[8:12], "little") for d in datas], dtype=np.int64)


@dataclass(frozen=True)
class InputCoverage:
    topic: str
    played: int  # samples published by the player
    estimated: int  # of them, those an estimate carries the stamp of

    @property
    def lost(self) -> int:
        return self.played - self.estimated

    @property
    def fraction(self) -> float:
        return self.estimated / self.played if self.played else 1.0


@dataclass(frozen=True)
class Coverage:
    inputs: tuple[InputCoverage, ...]
    estimates: int  # distinct estimate stamps received
    node: dict[str, str]  # NODE_KEYS of the estimator's last filter status (when recorded)
    recorded: int | None = None  # estimates in the recording (None: not recorded)

    @property
    def played(self) -> int:
        return sum(i.played for i in self.inputs)

    @property
    def lost(self) -> int:
        return sum(i.lost for i in self.inputs)

    @property
    def lost_fraction(self) -> float:
        return self.lost / self.played if self.played else 0.0

    @property
    def ok(self) -> bool:
        return self.lost_fraction <= MAX_LOST_FRACTION

    def as_dict(self) -> dict[str, Any]:
        return {"estimates": self.estimates, "played": self.played, "lost": self.lost,
                "lost_fraction": self.lost_fraction, "max_lost_fraction": MAX_LOST_FRACTION,
                "inputs": {i.topic: {"played": i.played, "estimated": i.estimated, "fraction": i.fraction}
                           for i in self.inputs}, "node": self.node}

    def lines(self) -> list[str]:
        out = ["coverage (played samples that yielded an estimate):"]
        for i in self.inputs:
            out.append(f"  {i.topic:10s} {i.estimated} of {i.played} ({100 * i.fraction:.2f} %), {i.lost} lost")
        verdict = "ok" if self.ok else f"FAILED: more than {100 * MAX_LOST_FRACTION:g} % lost"
        out.append(f"  lost {self.lost} of {self.played} samples ({100 * self.lost_fraction:.2f} %): {verdict}")
        if self.node:
            out.append("  node counts: " + ", ".join(f"{k} {v}" for k, v in self.node.items()))
        published = self.node.get("published estimates")
        if self.recorded is not None and published is not None and published.isdigit() \
                and self.recorded < int(published):
            out.append(f"  the recording holds {self.recorded} of the {published} estimates published "
                       "(the recorder fell behind)")
        return out


def played_stamps(bag: str | Path, topics: Sequence[str], *, start_s: float = 0.0,
                  duration_s: float | None = None) -> dict[str, NDArray[np.int64]]:
    """Header stamps (ns) of the input messages of ``topics`` the player publishes from ``bag``
    (its ``--start``/``--duration`` window of receive time, s from the bag start)."""
    raw = read_raw(bag, {t: INPUT_TYPES.get(t) for t in topics})
    if not raw:
        return {}
    first = min(int(ns[0]) for ns, _ in raw.values() if ns.size)
    lo = first + round(start_s * 1e9)
    hi = None if duration_s is None else lo + round(duration_s * 1e9)
    out = {}
    for topic, (ns, datas) in raw.items():
        keep = (ns >= lo) & (ns < hi) if hi is not None else ns >= lo
        out[topic] = header_stamps(d for d, k in zip(datas, keep.tolist(), strict=True) if k)
    return out


def recorded_estimate_stamps(recording: str | Path) -> NDArray[np.int64]:
    raw = read_raw(recording, {ODOMETRY: "nav_msgs/msg/Odometry"})
    return header_stamps(raw[ODOMETRY][1]) if ODOMETRY in raw else np.zeros(0, dtype=np.int64)


def last_values(recording: str | Path, status: str = FILTER_STATUS) -> dict[str, str]:
    """Key -> value of the last diagnostic status named ``status`` in a recording."""
    raw = read_raw(recording, {"/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"})
    out: dict[str, str] = {}
    for data in raw.get("/diagnostics", (None, []))[1]:
        for st in deserialize(data, "diagnostic_msgs/msg/DiagnosticArray").status:
            if st.name == status:
                out = {kv.key: kv.value for kv in st.values}
    return out


def node_counts(recording: str | Path) -> dict[str, str]:
    """NODE_KEYS of the last filter status of descent_estimator in a recording."""
    values = last_values(recording)
    return {k: values[k] for k in NODE_KEYS if k in values}


def coverage(played: dict[str, NDArray[np.int64]], estimate_stamps: Sequence[int] | NDArray[np.int64], *,
             node: dict[str, str] | None = None, recorded: int | None = None) -> Coverage:
    est = np.unique(np.asarray(estimate_stamps, dtype=np.int64))
    inputs = tuple(InputCoverage(topic, int(st.size), int(np.isin(st, est).sum())) for topic, st in played.items())
    return Coverage(inputs, int(est.size), node or {}, recorded)
