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

from .jit_cache import CacheGroup, cache_dirs, keep_fresh

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:  # pragma: no cover - depends on the installation
    import numba as _numba
except ImportError:  # pragma: no cover
    _numba = None

#: True when numba is installed and not disabled by ``PARACHUTE_ROS_NUMBA=0``.
AVAILABLE: bool = _numba is not None and os.environ.get("PARACHUTE_ROS_NUMBA", "1") != "0"


#: modules of this package that define @jit functions (they call each other)
JIT_MODULES = ("kernel", "fastpath", "dop853", "wind", "kernel3d", "dop853_3d")
_HERE = Path(__file__).resolve().parent
#: their cache entries are kept or dropped together (:mod:`.jit_cache`)
CACHE_GROUP = CacheGroup(anchor=_HERE / "kernel.py", modules=JIT_MODULES, marker="parachute_ros_jit.sha256",
                         sources=tuple(_HERE / f"{name}.py" for name in (*JIT_MODULES, "jit", "jit_cache")))


def _cache_dirs() -> list[Path]:
    """Directories where numba may keep the cache of the jitted modules of this package."""
    return cache_dirs(CACHE_GROUP.anchor)


def _drop_stale_cache() -> None:
    """Remove this package's numba cache entries unless they belong to the current sources."""
    keep_fresh(CACHE_GROUP, _cache_dirs())


if AVAILABLE:
    _drop_stale_cache()


def jit(func: F) -> F:
    """``numba.njit(cache=True)`` when :data:`AVAILABLE`, else ``func`` itself."""
    if not AVAILABLE:
        return func
    return cast(F, _numba.njit(cache=True)(func))


def compile_stats(func: object) -> tuple[int, int]:
    """(cache hits, cache misses) of a jitted function; (0, 0) without numba."""
    stats = getattr(func, "stats", None)
    if stats is None:
        return 0, 0
    return sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
