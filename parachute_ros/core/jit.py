"""Optional just-in-time compilation with numba (the ``fast`` extra).

:func:`jit` compiles a function with ``numba.njit(cache=True)`` when numba is importable and
returns it unchanged otherwise, so the decorated code is plain, typed Python that also runs
without numba. Set ``PARACHUTE_ROS_NUMBA=0`` in the environment to disable compilation even when
numba is installed (the simulator then uses its NumPy/SciPy path).

numba's on-disk cache is invalidated only when a function's own source file changes, not when a
compiled callee in another module does (the callee's code is linked into the caller's cache
entry). The jitted modules of this package call each other, so :func:`_drop_stale_cache` keeps
a fingerprint of all of them next to the cache and drops every cache entry of the package when
any of them changed (:mod:`.jit_cache`); otherwise an edit of :mod:`.kernel` would silently keep
running the old code inside :mod:`.dop853`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from parachute_ros.core.jit_cache import CacheGroup, cache_dirs, keep_fresh

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:  # pragma: no cover - depends on the installation
    import numba as _numba
except ImportError:  # pragma: no cover
    _numba = None

#: True when numba is installed and not disabled by ``PARACHUTE_ROS_NUMBA=0``.
AVAILABLE: bool = _numba is not None and os.environ.get("PARACHUTE_ROS_NUMBA", "1") != "0"


_HERE = Path(__file__).resolve().parent
_COMMON = (_HERE / "jit.py", _HERE / "jit_cache.py")
#: the model's jitted modules (they call each other) and the integrators that inline them
_MODEL = tuple(_HERE / "model" / f"{name}.py" for name in ("kernel", "fastpath", "wind", "kernel3d"))
_INTEGRATORS = tuple(_HERE / "simulation" / f"{name}.py" for name in ("dop853", "dop853_3d"))
#: one group per cache folder; a group's entries are kept or dropped together (:mod:`.jit_cache`)
CACHE_GROUPS = (
    CacheGroup(anchor=_MODEL[0], modules=tuple(p.stem for p in _MODEL), marker="parachute_ros_jit.sha256",
               sources=(*_MODEL, *_COMMON)),
    CacheGroup(anchor=_INTEGRATORS[0], modules=tuple(p.stem for p in _INTEGRATORS),
               marker="parachute_ros_jit.sha256", sources=(*_MODEL, *_INTEGRATORS, *_COMMON)),
)


def _cache_dirs(group: CacheGroup) -> list[Path]:
    """Directories where numba may keep the cache of ``group``'s modules."""
    return cache_dirs(group.anchor)


def _drop_stale_cache() -> None:
    """Remove this package's numba cache entries unless they belong to the current sources."""
    for group in CACHE_GROUPS:
        keep_fresh(group, _cache_dirs(group))


if AVAILABLE:
    _drop_stale_cache()


def jit(func: F) -> F:
    """``numba.njit(cache=True)`` when :data:`AVAILABLE`, else ``func`` itself."""
    if not AVAILABLE:
        return func
    return cast(F, _numba.njit(cache=True)(func))


def jit_nogil(func: F) -> F:
    """As :func:`jit`, the compiled function releasing the GIL while it runs (``nogil=True``): for
    a long loop over arrays that another thread may overlap (it must touch no Python object)."""
    if not AVAILABLE:
        return func
    return cast(F, _numba.njit(cache=True, nogil=True)(func))


def compile_stats(func: object) -> tuple[int, int]:
    """(cache hits, cache misses) of a jitted function; (0, 0) without numba."""
    stats = getattr(func, "stats", None)
    if stats is None:
        return 0, 0
    return sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
