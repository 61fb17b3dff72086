"""``parachute-ros play``: publish a bag over ROS 2 (raw CDR) with ``/clock``.

Core: :class:`parachute_ros.bag.player.BagPlayer` (usable in-process). SIGINT and SIGTERM stop
the playback cleanly (exit status 130).
"""

from __future__ import annotations

import argparse
import signal
from types import FrameType


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (or its .mcap / .db3 file)")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--start", type=float, default=0.0, help="skip this many s from the bag start (default 0)")
    parser.add_argument("--duration", type=float, help="play this many s of bag time (default: to the end)")
    parser.add_argument("--loop", action="store_true", help="start again at the end (until Ctrl-C)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics (default: all)")
    parser.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish a topic under another name")
    parser.add_argument("--wait-for-subscribers", type=float, default=5.0, metavar="S",
                        help="wait up to S seconds until every played topic has a subscriber (default 5, 0: no wait)")
    parser.add_argument("--ready-topics", nargs="+", metavar="TOPIC",
                        help="latched std_msgs/Bool ready topics to wait for (default: every */ready topic in the "
                             "graph, e.g. /descent_estimator/ready)")
    parser.add_argument("--ready-timeout", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds while a ready topic says false (default 300; 0: ignore them)")
    parser.add_argument("--clock-hz", type=float, default=100.0,
                        help="/clock publications per wall second (default 100)")
    parser.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    parser.add_argument("--reliability", choices=("recorded", "reliable", "best_effort"), default="recorded",
                        help="publisher reliability (default: as recorded in the bag)")
    parser.add_argument("--queue-depth", type=int, default=1000, help="minimum publisher history depth (default 1000)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from parachute_ros.bag.player import BagPlayer, PlayOptions, parse_remap

    options = PlayOptions(
        rate=args.rate, start_s=args.start, duration_s=args.duration, loop=args.loop, topics=args.topics,
        remap=parse_remap(args.remap), wait_for_subscribers_s=args.wait_for_subscribers,
        ready_topics=args.ready_topics, ready_timeout_s=args.ready_timeout, clock=not args.no_clock,
        clock_hz=args.clock_hz, queue_depth=args.queue_depth, reliability=args.reliability,
        progress_interval_s=0.0 if args.quiet else 1.0,
    )
    player = BagPlayer(args.bag, options)
    signal.signal(signal.SIGTERM, _terminate)
    stats = player.run()
    print(f"played {stats.messages} messages in {stats.wall_s:.3f} s wall time "
          f"({stats.bag_s:.3f} s of bag time, rate {args.rate:g}, {stats.loops} loop(s))")
    return 0
