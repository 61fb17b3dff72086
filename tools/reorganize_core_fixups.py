"""Fix-ups after tools/reorganize_core.py that depend on file locations (numba cache groups, their test)."""
# ruff: noqa: E501
from __future__ import annotations

from pathlib import Path


def rep(path, old, new, count=1):
    p = Path(path)
    t = p.read_text()
    assert t.count(old) == count, (path, old[:80], t.count(old))
    p.write_text(t.replace(old, new))


rep('parachute_ros/core/jit.py', '''#: modules of this package that define @jit functions (they call each other)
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
''', '''_HERE = Path(__file__).resolve().parent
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
''')
rep('parachute_ros/core/estimation/kernel.py', '''_HERE.parents[1] / "kernel.py",
             _HERE.parents[1] / "fastpath.py",''', '''_HERE.parents[1] / "model" / "kernel.py",
             _HERE.parents[1] / "model" / "fastpath.py",\n            ''')
rep('tests/test_fast_paths.py', '''    # numba keys a cache entry on its own file only; an edit of kernel.py must also drop the
    # entries of dop853.py, which contain the old kernel code
    monkeypatch.setattr(jit, "_cache_dirs", lambda: [tmp_path])
    ours = [tmp_path / "kernel.bicubic-71.py311.nbi", tmp_path / "dop853.integrate-150.py311.1.nbc"]
    other = tmp_path / "othermodule.f-3.py311.nbi"
    for f in (*ours, other):
        f.write_text("x")
    (tmp_path / "parachute_ros_jit.sha256").write_text("fingerprint of older sources")
    jit._drop_stale_cache()
    assert not any(f.exists() for f in ours) and other.exists()
    fingerprint = (tmp_path / "parachute_ros_jit.sha256").read_text()
    assert len(fingerprint) == 64
    ours[0].write_text("x")  # an entry compiled from the current sources stays
    jit._drop_stale_cache()
    assert ours[0].exists()''', '''    # numba keys a cache entry on its own file only; an edit of model/kernel.py must also drop the
    # entries of simulation/dop853.py (another cache folder), which contain the old kernel code
    folders = {g.anchor.parent.name: tmp_path / g.anchor.parent.name for g in jit.CACHE_GROUPS}
    for d in folders.values():
        d.mkdir()
        (d / "parachute_ros_jit.sha256").write_text("fingerprint of older sources")
    monkeypatch.setattr(jit, "_cache_dirs", lambda group: [folders[group.anchor.parent.name]])
    ours = [folders["model"] / "kernel.bicubic-71.py311.nbi",
            folders["simulation"] / "dop853.integrate-150.py311.1.nbc"]
    other = folders["model"] / "othermodule.f-3.py311.nbi"
    for f in (*ours, other):
        f.write_text("x")
    jit._drop_stale_cache()
    assert not any(f.exists() for f in ours) and other.exists()
    fingerprints = {(d / "parachute_ros_jit.sha256").read_text() for d in folders.values()}
    assert {len(f) for f in fingerprints} == {64} and len(fingerprints) == 2
    ours[0].write_text("x")  # an entry compiled from the current sources stays
    jit._drop_stale_cache()
    assert ours[0].exists()''')
rep('parachute_ros/core/estimation3d/_cache.py', 'sources=(*_jit.CACHE_GROUP.sources, ',
    'sources=(*dict.fromkeys(s for g in _jit.CACHE_GROUPS for s in g.sources),\n             ')
