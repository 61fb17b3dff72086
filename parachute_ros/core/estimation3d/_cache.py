"""numba cache hygiene for this package's compiled modules (:mod:`..jit_cache`).

numba invalidates a cache entry only when the function's own file changes; the compiled
modules here call each other and the 3-D kernel, and read module constants (the state layout)
from :mod:`.state`. :data:`CACHE_GROUP` drops every entry of this package when any of those
sources (this package's modules, the core's jitted modules, :mod:`..jit`, :mod:`..jit_cache`)
changed.
"""

from __future__ import annotations

from pathlib import Path

from parachute_ros.core import jit as _jit
from parachute_ros.core.jit_cache import CacheGroup, keep_fresh

MODULES = ("state", "rhs", "model", "ukf", "run", "outputs", "spatial_estimate")
_HERE = Path(__file__).resolve().parent

CACHE_GROUP = CacheGroup(
    anchor=_HERE / "model.py", modules=MODULES, marker="parachute_ros_estimator3d.sha256",
    sources=(*dict.fromkeys(s for g in _jit.CACHE_GROUPS for s in g.sources),
             *(_HERE / f"{name}.py" for name in MODULES)))


def drop_stale_cache() -> None:
    """Remove this package's cache entries unless they belong to the current sources."""
    keep_fresh(CACHE_GROUP)


if _jit.AVAILABLE:
    drop_stale_cache()
