"""Fingerprinted numba caches: a group of jitted modules is cached, or dropped, as a whole.

numba keys a cache entry on its own source file only, while the jitted modules of this package
call (and inline) each other: an edit of a callee would leave its old code inside the callers'
cache entries. A :class:`CacheGroup` names the modules whose entries live in one cache
directory and every source file their compiled code depends on; :func:`keep_fresh` (called at
import, before anything is compiled) compares a SHA-256 of those sources with the marker file in
the cache directory and, when it differs or is missing, deletes the group's entries and writes
the new marker.

The marker is written in the directory numba will use for the group's functions, which is
*created* here exactly as numba's own locators create it (user-provided ``NUMBA_CACHE_DIR``,
else the source folder's ``__pycache__`` when writable, else the user-wide cache): on a fresh
checkout with no ``__pycache__`` yet (e.g. ``PYTHONDONTWRITEBYTECODE=1``), a marker written
only into an existing folder would be missing after the first compile, and the next process
would delete the cache the first one built (and compile everything again).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True, kw_only=True)
class CacheGroup:
    """Jitted modules cached together.

    ``anchor``: a source file of the group (its folder locates the cache); ``modules``: base names
    of the modules whose cache entries belong to the group (``kernel`` for ``kernel.*.nbi``);
    ``sources``: every file the compiled code depends on; ``marker``: file name of the fingerprint.
    """

    anchor: Path
    modules: tuple[str, ...]
    sources: tuple[Path, ...]
    marker: str

    def fingerprint(self) -> str:
        digest = hashlib.sha256()
        for f in self.sources:
            digest.update(f.read_bytes())
        return digest.hexdigest()


def _probe() -> None:
    """A function for numba's locators (they read its first line number)."""


def cache_dirs(anchor: Path) -> list[Path]:
    """The folder numba caches ``anchor``'s functions in (first; created, as numba would), then
    the other folders it may have used before (existing ones only)."""
    try:
        from numba.core import caching, config
    except ImportError:  # pragma: no cover - numba is optional
        return []
    kinds: list[Any] = [caching.InTreeCacheLocator, caching.UserWideCacheLocator]
    if getattr(config, "CACHE_DIR", ""):
        kinds.insert(0, caching.UserProvidedCacheLocator)
    active: Path | None = None
    others: list[Path] = []
    for cls in kinds:
        try:  # numba internals: skip what does not apply
            if active is None:
                locator = cls.from_function(_probe, str(anchor))  # creates and checks the folder
                if locator is not None:
                    active = Path(locator.get_cache_path())
                    continue
            path = Path(cls(_probe, str(anchor)).get_cache_path())
        except Exception:
            continue
        if path.is_dir():
            others.append(path)
    return ([active] if active is not None else []) + [p for p in others if p != active]


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def keep_fresh(group: CacheGroup, dirs: Sequence[Path] | None = None) -> list[Path]:
    """Delete the group's cache entries in every folder (default :func:`cache_dirs`) whose marker
    is not the fingerprint of the current sources, and write the marker there; returns the folders
    that were cleared. Unwritable folders are skipped (numba then compiles without caching)."""
    fingerprint = group.fingerprint()
    cleared = []
    for d in cache_dirs(group.anchor) if dirs is None else dirs:
        marker = d / group.marker
        with contextlib.suppress(OSError):
            if marker.read_text() == fingerprint:
                continue
        try:
            for name in group.modules:
                for f in [*d.glob(f"{name}.*.nbi"), *d.glob(f"{name}.*.nbc")]:
                    f.unlink(missing_ok=True)
            if d.is_dir():
                _write_atomic(marker, fingerprint)
                cleared.append(d)
        except OSError:
            continue
    return cleared


def is_cached(group: CacheGroup, functions: Sequence[str]) -> bool:
    """Whether numba's cache holds entries of the current sources for every function named
    ``<module>.<qualname>`` (e.g. ``steps.sample_step``): a first call then loads instead of
    compiling (unless its argument types differ from the cached ones)."""
    dirs = cache_dirs(group.anchor)
    if not dirs:
        return False
    d = dirs[0]
    try:
        if (d / group.marker).read_text() != group.fingerprint():
            return False
    except OSError:
        return False
    return all(any(d.glob(f"{name}-*.nbi")) for name in functions)
