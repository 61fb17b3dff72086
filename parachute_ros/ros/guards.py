"""Input guards of ``descent_estimator``: what happens to a message before the filter sees it.

:class:`IntakeGuard` looks at every input message with the rmw message info rclpy passes to a
two-argument callback (``publication_sequence_number``, ``received_timestamp``):

* **loss**: a gap in the publisher's sequence numbers is messages that never reached the
  callback (overwritten in the subscription queue while the node was busy, or lost in
  best-effort transport). They are counted, by number, as ``node_rejected.<stream>.lost_before_node``.
  A sequence number that goes back (the publisher restarted, e.g. a bag player started again)
  starts a new count. With more than one publisher on the topic the numbers of the publishers
  interleave; gaps are then not counted (``intake.<stream>.publishers`` shows why). Messages
  published before the first one received cannot be told from a publisher that started earlier;
  ``intake.<stream>.first_sequence_number`` shows it (1: nothing missed at the start).
* **overload**: ``now - received_timestamp`` (system clock) is how long the message waited in the
  queue. An IMU message that waited more than ``node.max_backlog_s`` is dropped at once,
  counted as ``overload_shed`` (dropping costs microseconds, processing a millisecond or two, so
  the queue drains and the latency stays bounded). Barometer messages are never shed: they are
  an eighth of the traffic and the only altitude reference.
* **frame**: ``header.frame_id`` must equal ``node.imu_frame_id`` / ``node.baro_frame_id``; with
  the default ``""`` the first frame_id received on the topic is learned (shown in the
  diagnostics) and a later, different one is refused. Refusal reason ``wrong_frame_id``. The
  frame_id is only compared, never used for anything else (docs/security.md).

:func:`intake_report` adds the intake figures (an :class:`IntakeSnapshot`, taken by
:meth:`IntakeGuard.snapshot` once per diagnostics period) to the filter status and WARNs while an
input the mode uses is silent beyond its timeout although the other still arrives (the filter
then runs on prediction for that sensor, its uncertainty grows), and when messages were lost or
shed in the last diagnostics period.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from parachute_ros.ros.diagnostics import WARN, Status

PUBLISHER_CHECK_S = 1.0  # wall s between graph queries for the number of publishers of a topic
@dataclass
class StreamIntake:
    topic: str
    last_seq: int | None = None
    first_seq: int | None = None  # of the first message received (1 if nothing was missed at the start)
    lost: int = 0
    shed: int = 0
    restarts: int = 0  # sequence numbers went back
    publishers: int = 1
    checked_wall: float = -1e9
    frame_id: str | None = None  # learned or configured
    backlog_s: float = 0.0  # of the last message
    backlog_max_s: float = 0.0  # since the last report
    lost_period: int = 0
    shed_period: int = 0


class IntakeGuard:
    """The checks of the module docstring on one node's two inputs.

    ``topics``: stream (``imu``, ``baro``) -> resolved topic name; ``count_publishers``: the
    node's graph query; ``frame_id``: stream -> the configured frame_id (``""``: learn it);
    ``max_backlog_s``: the ``node.max_backlog_s`` now; ``rejections`` / ``window_counts``: the
    node's counters (stream -> reason -> n), incremented here for lost messages."""

    def __init__(self, topics: Mapping[str, str], *, count_publishers: Callable[[str], int],
                 frame_id: Callable[[str], str], max_backlog_s: Callable[[], float],
                 rejections: Mapping[str, Counter[str]], window_counts: Mapping[str, Counter[str]]) -> None:
        self.streams = {stream: StreamIntake(topic) for stream, topic in topics.items()}
        self._count_publishers = count_publishers
        self._frame_id = frame_id
        self._max_backlog_s = max_backlog_s
        self._rejections = rejections
        self._window = window_counts

    def _count(self, stream: str, reason: str, n: int) -> None:
        self._rejections[stream][reason] += n
        self._window[stream]["received"] += n
        self._window[stream]["rejected_by_node"] += n

    def _sequence(self, stream: str, s: StreamIntake, seq: int, wall: float) -> None:
        if wall - s.checked_wall > PUBLISHER_CHECK_S:
            s.publishers = int(self._count_publishers(s.topic))
            s.checked_wall = wall
        if s.first_seq is None:
            s.first_seq = seq
        if s.last_seq is not None:
            if seq <= s.last_seq:
                s.restarts += 1
            elif seq > s.last_seq + 1 and s.publishers <= 1:
                gap = seq - s.last_seq - 1
                s.lost += gap
                s.lost_period += gap
                self._count(stream, "lost_before_node", gap)
        s.last_seq = seq

    def admit(self, stream: str, msg: Any, info: Any) -> str | None:
        """None to go on with the message, else the reason it is refused (the caller counts it)."""
        s = self.streams[stream]
        wall = time.monotonic()
        info = info if isinstance(info, dict) else {}
        seq = info.get("publication_sequence_number")
        if isinstance(seq, int) and seq > 0:
            self._sequence(stream, s, seq, wall)
        expected = self._frame_id(stream) or s.frame_id
        frame = str(msg.header.frame_id)
        if expected is None:
            s.frame_id = frame  # learned from the first message
        elif frame != expected:
            return "wrong_frame_id"
        received = info.get("received_timestamp")
        if isinstance(received, int) and received > 0:
            s.backlog_s = max(0.0, (time.time_ns() - received) * 1e-9)
            s.backlog_max_s = max(s.backlog_max_s, s.backlog_s)
            limit = self._max_backlog_s()
            if stream == "imu" and limit > 0.0 and s.backlog_s > limit:
                s.shed += 1
                s.shed_period += 1
                return "overload_shed"
        return None

    def forget_frames(self) -> None:
        """Learn the frame_ids again (after ~/reset)."""
        for s in self.streams.values():
            s.frame_id = None


    def snapshot(self, *, max_backlog_s: float, held_now: int, ordering_restarts: int,
                 silent: dict[str, tuple[str, float]], all_silent: bool) -> IntakeSnapshot:
        """The figures of this period (frame_ids as the node uses them), and a new period."""
        streams = {}
        for stream, s in self.streams.items():
            streams[stream] = replace(s, frame_id=self._frame_id(stream) or s.frame_id or "(not seen yet)")
            s.backlog_max_s = 0.0
            s.lost_period = s.shed_period = 0
        return IntakeSnapshot(streams, max_backlog_s, held_now, ordering_restarts, silent, all_silent)


@dataclass(frozen=True)
class IntakeSnapshot:
    streams: dict[str, StreamIntake]  # copies, frame_id as shown
    max_backlog_s: float  # node.max_backlog_s
    held_now: int  # samples the ordering holds
    ordering_restarts: int  # stamps jumped back
    silent: dict[str, tuple[str, float]]  # stream -> (topic, s silent) of the used inputs beyond their timeout
    all_silent: bool  # every used input is silent (no new estimate)


def intake_report(snap: IntakeSnapshot, st: Status) -> None:
    """Intake values and the degraded-input warnings of the filter status."""
    for stream, s in snap.streams.items():
        pre = f"intake.{stream}"
        st.add(f"{pre}.frame_id", s.frame_id or "(not seen yet)")
        st.add(f"{pre}.lost_before_node", s.lost)
        st.add(f"{pre}.overload_shed", s.shed)
        st.add(f"{pre}.publishers", s.publishers)
        st.add(f"{pre}.publisher_restarts", s.restarts)
        st.add(f"{pre}.first_sequence_number", s.first_seq or 0)
        st.add(f"{pre}.backlog_ms", 1e3 * s.backlog_s)
        st.add(f"{pre}.backlog_max_ms (period)", 1e3 * s.backlog_max_s)
        if s.lost_period or s.shed_period:
            st.report(WARN, f"{stream}: {s.lost_period} messages lost before the node, {s.shed_period} shed "
                            f"(waited > {snap.max_backlog_s:g} s) in the last period: input "
                            "faster than the filter")
    st.add("ordering: held samples now", snap.held_now)
    st.add("ordering: restarts (stamps jumped back)", snap.ordering_restarts)
    if not snap.silent:
        return
    if snap.all_silent:
        st.report(WARN, "no input for " + ", ".join(f"{topic} {v:.1f} s" for topic, v in snap.silent.values())
                  + ": no new estimate")
        return
    for topic, silence in snap.silent.values():
        st.report(WARN, f"{topic} silent for {silence:.1f} s: the filter runs on prediction "
                        "for it, its uncertainty grows")
