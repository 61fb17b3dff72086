"""Running tasks on dask.distributed: a local cluster or an existing scheduler, one code path.

:func:`open_client` yields a ``dask.distributed.Client``: connected to ``scheduler``
(``tcp://host:8786``, a cluster started with ``dask scheduler`` / ``dask worker``), or to a
``LocalCluster`` of ``workers`` processes with one thread each (the estimator is single-threaded
Python and numba; processes, not threads, run it in parallel). :func:`map_tasks` submits one task
per item and yields ``(index, result, error)`` as tasks complete, with a tqdm progress bar; a task
that raises (or whose worker dies) yields its exception instead of stopping the others.

The local cluster's workers run without dask's statistical profiler and without its
``MALLOC_TRIM_THRESHOLD_=65536`` (glibc then returns freed memory to the system at once, and the
estimator's many small NumPy temporaries cost a third more CPU: 2.0 s instead of 1.5 s for
``bags/hemispherical_drop``), and with dask's periodic work slowed (:data:`QUIET_WORKER`). On a
remote cluster set the same in the workers' environment for the same effect
(``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``, ``DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s``,
``DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL=2s``,
``DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL=2s``, ``MALLOC_TRIM_THRESHOLD_`` unset). The
dashboard listens on a free local port (``client.dashboard_link``).

The workers import ``parachute_ros`` themselves: on a remote cluster it must be installed in
the workers' environment (the same version), and every path a task reads must be visible to them.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from parachute_ros.core.errors import ConfigError

#: Dask's periodic work in a worker process, slowed from its defaults (tick 20 ms, system monitor
#: 500 ms, memory monitor 100 ms): each wake-up takes the GIL from the task's thread, and at the
#: defaults a task costs 5-12 % more CPU on a worker than in a plain process, with these settings
#: within 4 % (docs/performance.md). The event-loop watchdog then warns after 3 s blocked instead
#: of 3 ticks, and memory limits are checked every 2 s.
QUIET_WORKER = {"distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "2s",
                "distributed.worker.memory.monitor-interval": "2s"}


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


@contextmanager
def open_client(*, workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A dask Client (see the module docstring); ``workers`` defaults to the number of CPUs."""
    try:
        import dask.distributed
    except ImportError as err:
        raise ConfigError("campaign: dask.distributed is not installed; "
                          "pip install 'parachute_ros[campaign]' (or \"dask[distributed]\")") from err
    dist: Any = dask.distributed  # untyped library
    if scheduler is not None:
        try:
            client = dist.Client(scheduler, timeout=30)
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError(f"--scheduler {scheduler!r}: cannot connect ({err})") from err
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError(f"--workers: must be >= 1, got {n!r}")
    import dask

    env = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
           if k != "MALLOC_TRIM_THRESHOLD_"}
    settings = {"distributed.worker.profile.enabled": False, "distributed.nanny.pre-spawn-environ": env,
                "distributed.scheduler.worker-saturation": 1.0, **QUIET_WORKER}
    with dask.config.set(settings), \
            dist.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                              silence_logs=logging.ERROR) as cluster, dist.Client(cluster) as client:
        yield client


def map_tasks(client: Any, fn: Callable[[Any], Any], items: Sequence[Any], *, keys: Sequence[str],
              desc: str, progress: bool = True) -> Iterator[tuple[int, Any, BaseException | None]]:
    """Run ``fn(item)`` per item on the cluster; yield (index, result or None, exception or None)
    in completion order. ``keys``: one unique dask key per task (names the task in the dashboard)."""
    if not items:
        return
    import dask.distributed
    from tqdm import tqdm

    dist: Any = dask.distributed

    futures = [client.submit(fn, item, key=key, pure=False) for item, key in zip(items, keys, strict=True)]
    index = {f.key: i for i, f in enumerate(futures)}
    with tqdm(total=len(futures), desc=desc, unit="task", disable=not progress) as bar:
        for future in dist.as_completed(futures):
            i = index[future.key]
            try:
                result = future.result()
            except Exception as err:  # the task raised, or its worker was lost
                yield i, None, err
            else:
                yield i, result, None
            finally:
                future.release()
                bar.update(1)
