"""``main()`` of a node: ``rclpy.init`` -> construct -> spin -> clean shutdown.

A node whose parameters are refused at start (:class:`~.params.ParameterError`, or any
:class:`ConfigError` while loading the system) prints ``<node>: error: <reason>`` on stderr and
exits with status 2. After construction the objects made so far are frozen out of the garbage
collector (``gc.freeze``: shorter collection pauses while spinning). SIGINT and SIGTERM (rclpy's
signal handlers) end the spin; the node is destroyed and the context shut down; exit status 0.
"""

from __future__ import annotations

import gc
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from rclpy.utilities import try_shutdown

from parachute_ros.core.errors import ConfigError

EXIT_BAD_PARAMETERS = 2


# ---- typed wrappers of rclpy calls that carry no annotations ------------------------------
def log(node: Node) -> Any:
    """The node's logger."""
    return node.get_logger()  # type: ignore[no-untyped-call]


def reliable(depth: int = 10) -> QoSProfile:
    """RELIABLE, KEEP_LAST(depth), VOLATILE: the output QoS of the nodes."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)  # type: ignore[no-untyped-call]


def qos(**kwargs: Any) -> QoSProfile:
    return QoSProfile(**kwargs)  # type: ignore[no-untyped-call]


def steady_clock() -> Clock:
    """Wall (monotonic) clock: timers on it keep running when a simulated /clock stops."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def replace_timer(node: Node, timer: Timer, period_s: float, callback: Callable[[], None]) -> Timer:
    """A new steady-clock timer in place of ``timer``."""
    timer.cancel()  # type: ignore[no-untyped-call]
    node.destroy_timer(timer)
    return node.create_timer(period_s, callback, clock=steady_clock())


def destroy(node: Node) -> None:
    node.destroy_node()  # type: ignore[no-untyped-call]


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    rclpy.init(args=sys.argv if args is None else args)
    try:
        try:
            node = factory()
        except ConfigError as err:
            print(f"{name}: error: {err}", file=sys.stderr, flush=True)
            return EXIT_BAD_PARAMETERS
        except KeyboardInterrupt:  # Ctrl-C during start-up: a clean exit as during the spin
            return 0
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            gc.collect()
            gc.freeze()  # the start-up objects (modules, compiled code, tables) never collected again:
            # a full collection then walks only what the node allocates afterwards (was ~55 ms pauses)
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.remove_node(node)
            destroy(node)
        return 0
    finally:
        try_shutdown()
