"""``main()`` of a node: ``rclpy.init`` -> construct -> spin -> clean shutdown.

A node whose parameters are refused at start (:class:`~.params.ParameterError`, or any
:class:`ConfigError` while loading the system) prints ``<node>: error: <reason>`` on stderr and
exits with status 2. After construction the objects made so far are frozen out of the garbage
collector (``gc.freeze``: shorter collection pauses while spinning). SIGINT and SIGTERM (rclpy's
signal handlers) end the spin; the node is destroyed and the context shut down; exit status 0,
also when the shutdown interrupted a callback and rclpy raised from it (a stop at any moment
exits 0; ``tests/test_nodes_stop.py``).
"""

from __future__ import annotations

import contextlib
import gc
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from rclpy.utilities import ok as rclpy_ok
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


def latched(depth: int = 1) -> QoSProfile:
    """RELIABLE, KEEP_LAST(depth), TRANSIENT_LOCAL: a late subscriber receives the last value."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,  # type: ignore[no-untyped-call]
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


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
    try:
        try:
            return _run(factory, name, args)
        except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C at any moment: a clean exit
            return 0
        except Exception:
            if rclpy_ok():
                raise
            # the signal handler shut the context down while rclpy was busy (in a callback's take:
            # "RuntimeError: Unable to convert call argument '0' ..."; while the node was being
            # built or destroyed: "RCLError: failed to create service: rcl node's context is
            # invalid"): a stop like any other
            return 0
    except KeyboardInterrupt:  # the same SIGINT's KeyboardInterrupt, raised by the handler chain
        return 0  # at the next bytecode, landed inside the handler above (1 in 100 stop cycles)
    finally:
        try:
            try_shutdown()
        except Exception:  # RCLError "rcl_shutdown already called": the signal handler shut the
            if rclpy_ok():  # context down between try_shutdown's check and its own call
                raise


def _run(factory: Callable[[], Node], name: str, args: list[str] | None) -> int:
    rclpy.init(args=sys.argv if args is None else args)
    try:
        node = factory()
    except ConfigError as err:
        print(f"{name}: error: {err}", file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETERS
    executor = SingleThreadedExecutor()
    try:
        executor.add_node(node)
        gc.collect()
        gc.freeze()  # the start-up objects (modules, compiled code, tables) never collected again:
        # a full collection then walks only what the node allocates afterwards (was ~55 ms pauses)
        executor.spin()
    finally:
        with contextlib.suppress(Exception):  # fails when the context is already shut down
            executor.remove_node(node)
        try:
            destroy(node)
        except Exception:
            if rclpy_ok():
                raise
    return 0
