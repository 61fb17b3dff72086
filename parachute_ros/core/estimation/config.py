"""Estimator configuration: the ``descent_estimator: ros__parameters:`` layout of estimator.yaml.

``load_estimator_config(path_or_dict)`` accepts a YAML path, the full mapping
``{descent_estimator: {ros__parameters: {...}}}`` (also under ``/**``), or the parameter mapping
itself, with flat dotted names or nested mappings (ROS flattens nested keys with dots). Every
value is checked against :data:`~.params.SPECS`: errors name the parameter, the value and the
allowed range or choices. Parameters not given keep their defaults. The result is the typed
table of :mod:`.params` (``cfg.gating.probability``).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.params import SECTIONS, SPEC_BY_NAME, SPECS, Parameters, ParameterSpec, ParamValue

NODE_NAME = "descent_estimator"

#: The settings of a synthetic calm-air drop (make-bag drops, the acceptance drops, ``montecarlo``:
#: their truth has no wind). The defaults are for real descents, where the air's vertical motion
#: moves the descent rate on 10 s scales (``model.vertical_wind``, docs/real_logs.md); in calm air
#: the wind state only opens a direction (the sink relative to the air against wind_up) that the
#: filter's model error leaks into, and the NEES over (theta, u, w, q) leaves its band
#: (msg_docs/estimator.md, Consistency). Tests and studies of calm-air drops pass these explicitly.
CALM_AIR: dict[str, ParamValue] = {"model.vertical_wind": False}


def _check(spec: ParameterSpec, value: Any) -> ParamValue:
    """Validated, canonically typed value of one parameter."""
    d = spec.default
    c = spec.constraint
    allowed = (f"one of {list(c)}" if isinstance(d, str)
               else "true or false" if isinstance(d, bool)
               else f"a number in [{c[0]:g}, {c[1]:g}]")
    bad = ConfigError(f"parameter {spec.name!r}: got {value!r}; allowed: {allowed}")
    if isinstance(d, bool):
        if not isinstance(value, bool):
            raise bad
        return value
    if isinstance(d, str):
        if not isinstance(value, str) or value not in c:
            raise bad
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise bad
    v = float(value)
    lo, hi = float(c[0]), float(c[1])
    if not math.isfinite(v) or v < lo or v > hi:
        raise bad
    if isinstance(d, int):
        if v != math.floor(v):
            raise ConfigError(f"parameter {spec.name!r}: got {value!r}; allowed: an integer in "
                              f"[{lo:g}, {hi:g}]")
        return int(v)
    return v


@dataclass(frozen=True)
class EstimatorConfig(Parameters):
    """Validated parameter values as the typed table of :mod:`.params` (``cfg.gating.probability``)."""

    @classmethod
    def defaults(cls) -> EstimatorConfig:
        return cls()

    @classmethod
    def from_values(cls, values: Mapping[str, ParamValue]) -> EstimatorConfig:
        """The configuration of flat dotted values (every name of :data:`SPECS`, validated)."""
        groups: dict[str, dict[str, ParamValue]] = {}
        for name, value in values.items():
            section, _, key = name.rpartition(".")
            groups.setdefault(section, {})[key] = value
        top = groups.pop("", {})
        return cls(**top, **{k: SECTIONS[k](**v) for k, v in groups.items()})  # type: ignore[arg-type]

    @property
    def values(self) -> dict[str, ParamValue]:
        """Flat dotted name -> value, in table order."""
        return {s.name: self[s.name] for s in SPECS}

    @staticmethod
    def parameter_specs() -> list[ParameterSpec]:
        """(name, default, description, (min, max) or choices) for declaring ROS parameters."""
        return list(SPECS)

    def with_updates(self, updates: Mapping[str, Any]) -> EstimatorConfig:
        """A new configuration with ``updates`` (flat dotted names) applied; raises
        :class:`ConfigError`."""
        new = self.values
        for name, value in updates.items():
            spec = SPEC_BY_NAME.get(name)
            if spec is None:
                close = difflib.get_close_matches(name, SPEC_BY_NAME, n=3)
                hint = f"; did you mean {close}?" if close else ""
                raise ConfigError(f"unknown estimator parameter {name!r}{hint}")
            new[name] = _check(spec, value)
        _cross_check(new)
        return EstimatorConfig.from_values(new)

    def __getitem__(self, name: str) -> ParamValue:
        """The value of a dotted name (``cfg["gating.probability"]``)."""
        section, _, key = name.rpartition(".")
        value: ParamValue = getattr(getattr(self, section) if section else self, key)
        return value

    def as_ros_parameters(self) -> dict[str, dict[str, dict[str, ParamValue]]]:
        """The ``descent_estimator: ros__parameters:`` mapping of these values."""
        return {NODE_NAME: {"ros__parameters": self.values}}


def _cross_check(values: Mapping[str, ParamValue]) -> None:
    lo, hi = values["limits.min_pressure_pa"], values["limits.max_pressure_pa"]
    if isinstance(lo, float) and isinstance(hi, float) and lo >= hi:
        raise ConfigError(f"parameter 'limits.min_pressure_pa': got {lo!r}; allowed: less than "
                          f"limits.max_pressure_pa = {hi!r}")


def _yaml_number(name: str, value: Any) -> Any:
    """PyYAML (YAML 1.1) reads ``1e-4`` as a string; YAML 1.2 (ROS) reads a number."""
    spec = SPEC_BY_NAME.get(name)
    if (spec is not None and isinstance(value, str) and not isinstance(spec.default, bool)
            and isinstance(spec.default, int | float)):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.update(_flatten(value, name))
        else:
            out[name] = _yaml_number(name, value)
    return out


def _parameters_of(doc: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    for node in (NODE_NAME, f"/{NODE_NAME}", f"/**/{NODE_NAME}", "/**"):  # rcl node keys
        if node in doc:
            section = doc[node]
            if not isinstance(section, Mapping) or "ros__parameters" not in section:
                raise ConfigError(f"{where}: {node!r} must contain a 'ros__parameters' mapping")
            params = section["ros__parameters"]
            if not isinstance(params, Mapping):
                raise ConfigError(f"{where}: {node}.ros__parameters must be a mapping")
            return params
    if "ros__parameters" in doc:
        raise ConfigError(f"{where}: ros__parameters must sit under the node name {NODE_NAME!r}")
    return doc


def load_estimator_config(source: str | Path | Mapping[str, Any] | None = None
                          ) -> EstimatorConfig:
    """Defaults updated by a YAML file (path) or mapping in the ROS parameter layout."""
    if source is None:
        return EstimatorConfig.defaults()
    if isinstance(source, Mapping):
        doc, where = source, "estimator configuration"
    else:
        path = Path(source)
        try:
            loaded = yaml.safe_load(path.read_text())
        except OSError as err:
            raise ConfigError(f"cannot read estimator configuration {str(path)!r}: "
                              f"{err.strerror}") from err
        except yaml.YAMLError as err:
            raise ConfigError(f"{path}: invalid YAML: {err}") from err
        if not isinstance(loaded, Mapping):
            raise ConfigError(f"{path}: expected a mapping at the top level")
        doc, where = loaded, str(path)
    return EstimatorConfig.defaults().with_updates(_flatten(_parameters_of(doc, where)))
