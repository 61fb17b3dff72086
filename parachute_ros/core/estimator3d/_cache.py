"""numba cache hygiene for this package's compiled modules (as :func:`..jit._drop_stale_cache`).

numba invalidates a cache entry only when the function's own file changes; the compiled
modules here call each other and the 3-D kernel, and read module constants (the state layout)
from :mod:`.state`. Every entry of this package is dropped when any of those sources changed.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from .. import jit as _jit

MODULES = ("state", "model", "ukf", "run")
_HERE = Path(__file__).resolve().parent


def _cache_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        from numba.core import caching, config
    except ImportError:  # pragma: no cover
        return dirs
    kinds: list[Any] = [caching.InTreeCacheLocator, caching.UserWideCacheLocator]
    if getattr(config, "CACHE_DIR", ""):
        kinds.insert(0, caching.UserProvidedCacheLocator)
    for cls in kinds:
        try:  # numba internals: skip what does not apply
            locator: Any = cls(_cache_dirs, str(_HERE / "model.py"))
            dirs.append(Path(locator.get_cache_path()))
        except Exception:
            continue
    return dirs


def drop_stale_cache() -> None:
    """Remove this package's cache entries unless they belong to the current sources."""
    digest = hashlib.sha256()
    core = _HERE.parent
    for name in (*_jit.JIT_MODULES, "jit"):
        digest.update((core / f"{name}.py").read_bytes())
    for name in MODULES:
        digest.update((_HERE / f"{name}.py").read_bytes())
    fingerprint = digest.hexdigest()
    for d in _cache_dirs():
        marker = d / "parachute_ros_estimator3d.sha256"
        try:
            if marker.read_text() == fingerprint:
                continue
        except OSError:
            pass
        try:
            for name in MODULES:
                for f in [*d.glob(f"{name}.*.nbi"), *d.glob(f"{name}.*.nbc")]:
                    f.unlink(missing_ok=True)
            if d.is_dir():
                marker.write_text(fingerprint)
        except OSError:
            continue


if _jit.AVAILABLE:
    drop_stale_cache()
