"""Small validating reader for nested configuration mappings.

Every error names the dotted path of the field and the offending value::

    Section(data, "store").number("mass_kg", minimum=0.0, exclusive=True)
    -> ConfigError("store.mass_kg: must be > 0, got -3.0")

:meth:`Section.finish` refuses keys that were never read (typos are errors, not silently ignored).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from parachute_ros.core.errors import ConfigError

_MISSING = object()


class Section:
    """Typed access to one mapping of a configuration tree, tracking which keys were read."""

    def __init__(self, data: object, path: str) -> None:
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(f"{path or 'document'}: expected a mapping, got {data!r}")
        self._data: Mapping[str, Any] = data
        self._path = path
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        """Dotted path of ``name`` inside this section."""
        return f"{self._path}.{name}" if self._path else name

    def has(self, name: str) -> bool:
        return name in self._data and self._data[name] is not None

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        self._seen.add(name)
        if name not in self._data or self._data[name] is None:
            if default is _MISSING:
                raise ConfigError(f"{self.key(name)}: required field is missing")
            return default
        return self._data[name]

    def section(self, name: str, *, required: bool = False) -> Section:
        if required and name not in self._data:
            raise ConfigError(f"{self.key(name)}: required section is missing")
        return Section(self.raw(name, {}), self.key(name))

    def number(
        self,
        name: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive: bool = False,
    ) -> float:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{self.key(name)}: must be a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(f"{self.key(name)}: must be finite, got {value!r}")
        if minimum is not None and (v <= minimum if exclusive else v < minimum):
            op = ">" if exclusive else ">="
            raise ConfigError(f"{self.key(name)}: must be {op} {minimum:g}, got {value!r}")
        if maximum is not None and v > maximum:
            raise ConfigError(f"{self.key(name)}: must be <= {maximum:g}, got {value!r}")
        return v

    def optional_number(self, name: str, **kwargs: Any) -> float | None:
        if not self.has(name):
            self._seen.add(name)
            return None
        return self.number(name, **kwargs)

    def integer(self, name: str, default: Any = _MISSING, *, minimum: int | None = None) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{self.key(name)}: must be an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise ConfigError(f"{self.key(name)}: must be >= {minimum}, got {value!r}")
        return value

    def string(self, name: str, default: Any = _MISSING, *, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise ConfigError(f"{self.key(name)}: must be a string, got {value!r}")
        if choices and value not in choices:
            raise ConfigError(f"{self.key(name)}: must be one of {list(choices)}, got {value!r}")
        return value

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.key(name)}: must be true or false, got {value!r}")
        return value

    def vector(self, name: str, length: int, default: Any = _MISSING) -> tuple[float, ...]:
        value = self.raw(name, default)
        if not isinstance(value, list | tuple) or len(value) != length:
            raise ConfigError(f"{self.key(name)}: must be a list of {length} numbers, got {value!r}")
        out = []
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, int | float) or not math.isfinite(item):
                raise ConfigError(f"{self.key(name)}[{i}]: must be a finite number, got {item!r}")
            out.append(float(item))
        return tuple(out)

    def finish(self) -> None:
        """Raise on keys that were present but never read."""
        unknown = sorted(set(self._data) - self._seen)
        if unknown:
            raise ConfigError(
                f"{self._path or 'document'}: unknown key {unknown[0]!r}"
                + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else "")
                + f"; allowed keys are {sorted(self._seen)}"
            )


def set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``tree['a']['b'] = value`` for ``dotted == 'a.b'``, creating mappings as needed."""
    parts = dotted.split(".")
    if not all(parts):
        raise ConfigError(f"override key {dotted!r} is not a dotted path like 'store.mass_kg'")
    node = tree
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = {}
            node[part] = child
        if not isinstance(child, dict):
            raise ConfigError(f"override {dotted!r}: {part!r} is not a section")
        node = child
    node[parts[-1]] = value


def read_yaml(path: Path) -> dict[str, Any]:
    """The top-level mapping of a YAML file; unreadable files, bad YAML and non-mappings are refused."""
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read {str(path)!r}: {err.strerror}") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: invalid YAML: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data
