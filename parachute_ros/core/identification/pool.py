"""Independent filter runs of an identification on several cores.

Every column of a finite-difference Jacobian, every point of the tau profile and of the slices
is a filter run (:meth:`.likelihood.Criterion.residuals`) that depends on its parameter values
only. :class:`Workers` maps a function over such points in threads: the filter's compiled loop
(:func:`parachute_ros.core.estimation.blocks.run_block`) releases the GIL while it runs, so the
runs overlap; the Python around it (the estimator's set-up, the residual bookkeeping, about a
tenth of a run) does not. Without numba (``PARACHUTE_ROS_NUMBA=0``) the loop is Python and the
default is one worker. Each run computes exactly what it computes alone, in the same order,
so the results do not depend on the number of workers; they come back in the order of the
points. One worker (or a single point) evaluates in the calling thread.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from types import TracebackType
from typing import TypeVar

from parachute_ros.core import jit
from parachute_ros.core.errors import ConfigError

T = TypeVar("T")
R = TypeVar("R")
#: default upper bound of the workers: most batches are small (a trial step of the line search
#: with its extrapolations: up to 4 runs; a 5-parameter Jacobian: 10), more cores would mostly wait
MAX_DEFAULT_WORKERS = 4


def default_workers() -> int:
    """The cores this process may run on (``sched_getaffinity``, else ``os.cpu_count()``),
    at most :data:`MAX_DEFAULT_WORKERS`; 1 without numba (the filter loop is Python then and
    holds the GIL: threads would only take turns)."""
    if not jit.AVAILABLE:
        return 1
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(n, MAX_DEFAULT_WORKERS))


def check_workers(workers: int | None) -> int:
    """``workers`` (None: :func:`default_workers`) checked: an int >= 1."""
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers: must be an integer >= 1, got {workers!r}")
    return workers


def locked(progress: Callable[[str], None] | None) -> Callable[[str], None] | None:
    """``progress`` called under a lock (the runs of :class:`Workers` report from their threads)."""
    if progress is None:
        return None
    lock = threading.Lock()
    report = progress

    def call(what: str) -> None:
        with lock:
            report(what)

    return call


class Workers:
    """A thread pool of ``workers`` threads (created on first use, shut down by :meth:`close` or
    on leaving a ``with`` block); :meth:`map` evaluates in order of the points."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = check_workers(workers)
        self._pool: ThreadPoolExecutor | None = None

    def map(self, fn: Callable[[T], R], points: Sequence[T]) -> list[R]:
        """``[fn(p) for p in points]``, the points evaluated concurrently; the first exception
        raised by a point is raised here (after the other points finished)."""
        if self.workers == 1 or len(points) < 2:
            return [fn(p) for p in points]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="identify")
        futures = [self._pool.submit(fn, p) for p in points]
        wait(futures)
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


#: the serial evaluator (the default of the functions that take ``workers``)
SERIAL = Workers(1)
