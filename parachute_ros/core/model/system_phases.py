"""A system file with one system per flight phase: ``phases: {drogue: FILE, main: FILE}``.

``parachute-ros estimate --system prometheus`` (``config/systems/prometheus.yaml``) estimates the
drogue and the main steady phases of the log (:mod:`.phases`) each with its own system. The
names are system files or presets of ``config/systems``, relative paths from the file's folder.
A file without ``phases`` is an ordinary system, used for every phase.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.paths import resolve
from parachute_ros.core.validate import read_yaml

PHASE_NAMES = ("drogue", "main", "descent")


def load_phase_systems(source: str | Path, *, overrides: list[str] | dict[str, Any] | None = None
                       ) -> tuple[System, dict[str, System]]:
    """(the system of the first phase, {phase: system}); ``overrides`` apply to every system.
    A plain system file gives ({}) as the phase mapping."""
    path = resolve(source, "systems")
    data = read_yaml(path)
    if not isinstance(data, dict) or "phases" not in data:
        return load_system(path, overrides=overrides), {}
    phases = data["phases"]
    extra = sorted(set(data) - {"name", "description", "phases"})
    if extra:
        raise ConfigError(f"{path}: a phases file holds only name, description and phases; got {extra}")
    if not isinstance(phases, dict) or not phases:
        raise ConfigError(f"{path}: phases: expected a mapping of phase to system file, got {phases!r}")
    systems: dict[str, System] = {}
    for phase, ref in phases.items():
        if phase not in PHASE_NAMES:
            raise ConfigError(f"{path}: phases.{phase}: unknown phase; known: {list(PHASE_NAMES)}")
        if not isinstance(ref, str):
            raise ConfigError(f"{path}: phases.{phase}: expected a system file or preset name, got {ref!r}")
        local = path.parent / ref
        try:
            systems[phase] = load_system(local if local.is_file() else ref, overrides=overrides)
        except ConfigError as err:
            raise ConfigError(f"{path}: phases.{phase}: {err}") from err
    return next(iter(systems.values())), systems
