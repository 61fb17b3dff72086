"""The input hash of a campaign bag: what decides whether its stored result is still valid.

SHA-256 over the bag's files (names and bytes), every phase's window and loaded system (all fields
of the :class:`~parachute_ros.core.model.system.System`, tables included, so a changed system file, an
override or a changed canopy/apparent-mass file it refers to all count), the estimator
configuration after the file, the ``params`` and the mode (every parameter value), the
convergence time, and the package version. The result of a bag is stored in
``<out>/results/<key>.json`` with its hash; a rerun recomputes a bag whose hash differs or whose
file is missing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from parachute_ros import __version__
from parachute_ros.campaign.manifest import BagSpec
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import load_estimator_config

CHUNK = 1 << 20


def _feed(h: Any, obj: Any) -> None:
    """Canonical bytes of dataclasses, mappings, sequences, arrays and scalars."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"<{type(obj).__name__}".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _feed(h, getattr(obj, f.name))
        h.update(b">")
    elif isinstance(obj, Mapping):
        h.update(b"{")
        for k in sorted(obj, key=str):
            h.update(repr(k).encode())
            _feed(h, obj[k])
        h.update(b"}")
    elif isinstance(obj, list | tuple):
        h.update(b"[")
        for v in obj:
            _feed(h, v)
        h.update(b"]")
    elif isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    else:
        h.update(repr(obj).encode())


def digest_of(obj: Any) -> str:
    """SHA-256 hex digest of the canonical bytes of ``obj`` (dataclasses, mappings, arrays...)."""
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def bag_files(path: Path) -> list[Path]:
    """The files of a bag (a directory's files, or the file itself)."""
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.is_file())
    if path.is_file():
        return [path]
    raise ConfigError(f"bag {str(path)!r}: no such file or directory")


def input_hash(spec: BagSpec) -> str:
    """The hex digest described in the module docstring; raises ConfigError for a missing bag."""
    h = hashlib.sha256()
    h.update(f"parachute_ros {__version__}\n".encode())
    for p in bag_files(spec.path):
        h.update(str(p.relative_to(spec.path) if p != spec.path else p.name).encode())
        with p.open("rb") as fh:
            while chunk := fh.read(CHUNK):
                h.update(chunk)
    for phase in spec.phases:
        _feed(h, (phase.name, phase.start_s, phase.end_s))
        _feed(h, phase.system)
    cfg = load_estimator_config(spec.config).with_updates(spec.params)
    _feed(h, (dict(cfg.values), spec.mode, spec.convergence_time_s))
    return h.hexdigest()


def result_key(spec: BagSpec) -> str:
    """File-name key of a bag's stored result: its name and a digest of its label."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", spec.path.name or "bag")[:60]
    return f"{stem}-{hashlib.sha1(spec.label.encode()).hexdigest()[:10]}"


def read_result(path: Path, digest: str) -> list[dict[str, Any]] | None:
    """The stored rows if ``path`` holds a result with hash ``digest``, else None."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("input_hash") != digest or not isinstance(doc.get("rows"), list):
        return None
    return list(doc["rows"])


def write_result(path: Path, digest: str, rows: list[dict[str, Any]]) -> None:
    """Store ``rows`` with their input hash (written to a temporary file, then renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"input_hash": digest, "rows": rows}, indent=1, default=float) + "\n")
    tmp.replace(path)
