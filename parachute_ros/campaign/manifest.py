"""The campaign manifest: which bags, with which system (per bag or per phase) and estimator settings.

A manifest is a YAML mapping; every field but ``bags`` is optional, and a bag's field overrides
the top-level one of the same name (``overrides`` and ``params`` are merged key by key)::

    system: default                 # preset name or YAML path (default: default)
    overrides: {store.mass_kg: 62}  # system fields, dotted keys (as --set)
    config: estimator.yaml          # estimator parameters (config/estimator.yaml layout)
    params: {baro.noise_std: 25}    # estimator parameters, dotted names (as --param)
    mode: auto                      # auto | imu_baro | baro_only | imu_only
    convergence_time_s: 5           # RMS, NEES and the descent statistics start this long
                                    # after a phase's first estimate
    bags:
      - bags/hemispherical_drop     # a bare path: the top-level settings
      - path: bags/cruciform_4to1_drop
        system: cruciform_4to1
      - path: bags/prometheus_telemetrum
        params: {baro.noise_std: 30, initial.drag_scale_std: 0.3, process_noise.drag_scale: 0.01,
                 model.max_step_s: 0.05}       # the settings of msg_docs/estimator.md
        phases:                     # time windows, s after the bag's first sample
          - {name: drogue, start_s: 32.3, end_s: 159.8, system: prometheus_drogue}
          - {name: main, start_s: 159.8, end_s: 222.3, system: prometheus_main}

Relative paths (bags, system files, config) are taken from the manifest's directory; a system
that is no file there is a preset name. A bag without ``phases`` is one phase ``all`` (the whole
bag). Each phase is estimated like ``parachute-ros estimate BAG --system S --start T0 --end T1
--no-calibrate`` (``bag_estimate.estimate_bag``, the same computation; a fresh filter over the
window, times after the bag's first sample) and gives one row of the campaign table, keyed (bag, phase);
``bag`` is the path as written in the manifest (or on the command line). Every system is loaded
when the manifest is read, so a bad field fails before any work starts, with its place
(``bags[2].phases[0].system``) and value in the message.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from parachute_ros.campaign.bag_estimate import MODES
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import load_estimator_config
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.validate import Section

ALL = "all"  # the phase of a bag without phases


@dataclass(frozen=True)
class PhaseSpec:
    name: str
    start_s: float | None  # s after the bag's first sample; None: from the start
    end_s: float | None  # None: to the end
    system: System


@dataclass(frozen=True)
class BagSpec:
    label: str  # the path as written: the ``bag`` column of the table
    path: Path  # where the workers read it
    phases: tuple[PhaseSpec, ...]
    config: Path | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    mode: str = "auto"
    convergence_time_s: float = 5.0


def parse_assignments(items: list[str], option: str) -> dict[str, Any]:
    """``name=value`` strings (``--set``, ``--param``) -> {name: YAML value}."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{option} {item!r}: expected name=value")
        name, value = item.split("=", 1)
        out[name.strip()] = yaml.safe_load(value)
    return out


def _mapping(sec: Section, name: str, base: Mapping[str, Any]) -> dict[str, Any]:
    value = sec.raw(name, {})
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ConfigError(f"{sec.key(name)}: must be a mapping of dotted names to values, got {value!r}")
    return {**base, **value}


def _system(where: str, source: str, overrides: Mapping[str, Any], root: Path) -> System:
    local = root / source
    try:
        return load_system(local if local.is_file() else source, overrides=dict(overrides))
    except ConfigError as err:
        raise ConfigError(f"{where}: {source!r} (overrides {dict(overrides)!r}): {err}") from err


def _phases(sec: Section, system: str, overrides: dict[str, Any], root: Path) -> tuple[PhaseSpec, ...]:
    items = sec.raw("phases", None)
    if items is None:
        return (PhaseSpec(ALL, None, None, _system(sec.key("system"), system, overrides, root)),)
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{sec.key('phases')}: must be a non-empty list of phases, got {items!r}")
    out: list[PhaseSpec] = []
    for i, item in enumerate(items):
        ps = Section(item, f"{sec.key('phases')}[{i}]")
        name = ps.string("name")
        if name in (p.name for p in out):
            raise ConfigError(f"{ps.key('name')}: phase {name!r} is given twice")
        start = ps.optional_number("start_s", minimum=0.0)
        end = ps.optional_number("end_s", minimum=0.0)
        if start is not None and end is not None and end <= start:
            raise ConfigError(f"{ps.key('end_s')}: must be > start_s {start:g}, got {end!r}")
        source = ps.string("system", system)
        phase_overrides = _mapping(ps, "overrides", overrides)
        ps.finish()
        out.append(PhaseSpec(name, start, end, _system(ps.key("system"), source, phase_overrides, root)))
    return tuple(out)


def _bag(item: Any, where: str, top: dict[str, Any], root: Path) -> BagSpec:
    sec = Section({"path": item} if isinstance(item, str) else item, where)
    label = sec.string("path")
    path = Path(label) if Path(label).is_absolute() else root / label
    system = sec.string("system", top["system"])
    overrides = _mapping(sec, "overrides", top["overrides"])
    config = sec.raw("config", top["config"])
    if config is not None and not isinstance(config, str | Path):
        raise ConfigError(f"{sec.key('config')}: must be a file path, got {config!r}")
    cfg_path = None if config is None else Path(config) if Path(config).is_absolute() else root / config
    params = _mapping(sec, "params", top["params"])
    mode = sec.string("mode", top["mode"], choices=MODES)
    conv = sec.number("convergence_time_s", top["convergence_time_s"], minimum=0.0)
    phases = _phases(sec, system, overrides, root)
    sec.finish()
    try:  # the estimator parameters are checked here, the mode against the bag's sensors later
        load_estimator_config(cfg_path).with_updates(params)
    except ConfigError as err:
        raise ConfigError(f"{where} ({label}): {err}") from err
    return BagSpec(label, path, phases, cfg_path, params, mode, conv)


def parse_manifest(data: Any, *, root: Path, where: str = "manifest") -> list[BagSpec]:
    """The bags of a manifest mapping (see the module docstring); ``root``: base of relative paths."""
    doc = Section(data, "")
    top: dict[str, Any] = {
        "system": doc.string("system", "default"),
        "overrides": _mapping(doc, "overrides", {}),
        "config": doc.raw("config", None),
        "params": _mapping(doc, "params", {}),
        "mode": doc.string("mode", "auto", choices=MODES),
        "convergence_time_s": doc.number("convergence_time_s", 5.0, minimum=0.0),
    }
    items = doc.raw("bags")
    doc.finish()
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{where}: bags: must be a non-empty list of bag paths or mappings, got {items!r}")
    bags = [_bag(item, f"bags[{i}]", top, root) for i, item in enumerate(items)]
    seen: set[str] = set()
    for i, b in enumerate(bags):
        if b.label in seen:
            raise ConfigError(f"bags[{i}].path: bag {b.label!r} is listed twice")
        seen.add(b.label)
    return bags


def load_manifest(path: str | Path) -> list[BagSpec]:
    """Read and validate a manifest file (relative paths from its directory)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as err:
        raise ConfigError(f"manifest {str(p)!r}: cannot read it ({err.strerror or err})") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"manifest {str(p)!r}: invalid YAML: {err}") from err
    try:
        return parse_manifest(data, root=p.resolve().parent, where=str(p))
    except ConfigError as err:
        raise ConfigError(f"manifest {str(p)!r}: {err}") from err


def bags_from_arguments(paths: list[str], *, system: str, overrides: Mapping[str, Any], config: str | None,
                        params: Mapping[str, Any], mode: str, convergence_time_s: float) -> list[BagSpec]:
    """The campaign of ``parachute-ros campaign BAGS...``: the same settings for every bag."""
    data = {"system": system, "overrides": dict(overrides), "config": config, "params": dict(params),
            "mode": mode, "convergence_time_s": convergence_time_s, "bags": list(paths)}
    return parse_manifest(data, root=Path.cwd(), where="command line")
