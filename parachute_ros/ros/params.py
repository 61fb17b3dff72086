"""Declared, described, range-checked ROS 2 parameters.

:func:`declare` declares every :class:`Spec` with a ``ParameterDescriptor`` (description, type,
``FloatingPointRange`` / ``IntegerRange``, choices in ``additional_constraints``), taking values from
``--ros-args --params-file`` / ``-p``. Problems at start (wrong type, out of range, rejected by
the node's own validator) raise :class:`ParameterError` naming parameter, value and the allowed
range; the node's ``main`` prints it and exits with status 2. A parameter the node does not have
(a shared ``/**`` file's, or a typo) is logged as a warning with the closest known name and
ignored, as ROS nodes do. Only public rclpy API is used (:class:`ParameterNode`).

:class:`Guard` validates changes at runtime (``ros2 param set``, ``SetParameters``): the node's
``validate`` callback raises :class:`ConfigError` for a bad set, which is refused with that text as
the ``SetParametersResult.reason``; accepted sets go to ``apply``.

An integer written for a floating-point parameter (``gain: 1`` instead of ``1.0``) is accepted and
converted in the parameters file, as the offline tools do when they read the same YAML.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from parachute_ros.core.errors import ConfigError
from parachute_ros.ros.runtime import log

Value = bool | int | float | str | list[float] | list[str]
# parameters every node accepts without declaring them itself
BUILTIN = ("use_sim_time", "start_type_description_service")


class Values(dict[str, Value]):
    """Parameter values with typed accessors (the specs guarantee the types)."""

    def number(self, name: str) -> float:
        v = self[name]
        assert isinstance(v, int | float) and not isinstance(v, bool), (name, v)
        return float(v)

    def integer(self, name: str) -> int:
        v = self[name]
        assert isinstance(v, int) and not isinstance(v, bool), (name, v)
        return v

    def text(self, name: str) -> str:
        v = self[name]
        assert isinstance(v, str), (name, v)
        return v

    def strings(self, name: str) -> list[str]:
        v = self[name]
        assert isinstance(v, list), (name, v)
        return [str(x) for x in v]


class ParameterError(ConfigError):
    """A parameter refused at start; the message names parameter, value and allowed range."""


@dataclass(frozen=True)
class Spec:
    name: str
    default: Value
    description: str
    constraint: tuple[float, float] | tuple[str, ...] | None = None  # (min, max) or choices
    read_only: bool = False
    list_kind: str = ""  # "str_list" or "float_list" for an empty default list

    @property
    def kind(self) -> str:
        d = self.default
        if self.list_kind:
            return self.list_kind
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "int"
        if isinstance(d, float):
            return "float"
        if isinstance(d, str):
            return "str"
        if all(isinstance(v, str) for v in d):
            return "str_list" if d else "float_list"
        return "float_list"

    def describe_allowed(self) -> str:
        c = self.constraint
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return f"one of {list(c)}" if c else "a string"
        if c and self.kind in ("int", "float"):
            return f"{'an integer' if self.kind == 'int' else 'a number'} in [{c[0]:g}, {c[1]:g}]"
        return {"float_list": "a list of numbers", "str_list": "a list of strings"}.get(
            self.kind, "a number")


def spec_from_core(core: Any) -> Spec:
    """A :class:`Spec` from a core ``ParameterSpec`` (name, default, description, constraint)."""
    default = list(core.default) if isinstance(core.default, list | tuple) else core.default
    return Spec(core.name, default, core.description, tuple(core.constraint))


def descriptor(spec: Spec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only)
    d.type = {"bool": ParameterType.PARAMETER_BOOL, "int": ParameterType.PARAMETER_INTEGER,
              "float": ParameterType.PARAMETER_DOUBLE, "str": ParameterType.PARAMETER_STRING,
              "float_list": ParameterType.PARAMETER_DOUBLE_ARRAY,
              "str_list": ParameterType.PARAMETER_STRING_ARRAY}[spec.kind]
    c = spec.constraint
    if spec.kind == "float" and c:
        d.floating_point_range = [FloatingPointRange(from_value=float(c[0]), to_value=float(c[1]),
                                                     step=0.0)]
    elif spec.kind == "int" and c:
        lo, hi = (int(max(min(float(v), 2**62), -(2**62))) for v in c[:2])
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    elif spec.kind == "str" and c:
        d.additional_constraints = "one of: " + ", ".join(str(v) for v in c)
    if spec.read_only:
        d.additional_constraints = (d.additional_constraints + "; " if d.additional_constraints
                                    else "") + "read-only: set it at start (params file or -p)"
    return d


def _untyped(d: ParameterDescriptor) -> ParameterDescriptor:
    """rclpy sets the type itself when the default is a Parameter.Type."""
    d.type = ParameterType.PARAMETER_NOT_SET
    return d


def plain(value: Any) -> Value:
    """A parameter value as a plain Python value (arrays become lists)."""
    if isinstance(value, bool | int | float | str):
        return value
    return list(value)


def check_value(spec: Spec, value: Any) -> Value:
    """``value`` checked against ``spec``; raises ConfigError naming parameter, value, range."""
    bad = ConfigError(f"parameter {spec.name!r}: got {value!r}; allowed: {spec.describe_allowed()}")
    kind = spec.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad
        return value
    if kind == "str":
        if not isinstance(value, str) or (spec.constraint and value not in spec.constraint):
            raise bad
        return value
    if kind in ("float_list", "str_list"):
        if isinstance(value, str | bytes) or not hasattr(value, "__iter__"):
            raise bad  # a string would otherwise become a list of its characters
        items = plain(value)
        assert isinstance(items, list)
        if kind == "str_list" and not all(isinstance(v, str) for v in items):
            raise bad
        if kind == "float_list" and not all(isinstance(v, int | float) and not isinstance(v, bool)
                                            and math.isfinite(v) for v in items):
            raise bad
        return items
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise bad
    if kind == "int" and float(value) != math.floor(value):
        raise bad
    c = spec.constraint
    if c and not float(c[0]) <= float(value) <= float(c[1]):
        raise bad
    return int(value) if kind == "int" else float(value)


_MISSING = object()


class ParameterNode(Node):
    """A ``Node`` that keeps the parameters given at start as :attr:`given_parameters`.

    Given = from ``--params-file`` / ``-p`` (including a shared ``/**`` section) and the
    ``parameter_overrides`` argument. rclpy's documented
    ``automatically_declare_parameters_from_overrides`` hands them, during construction, to the
    public :meth:`declare_parameters` (with ``ignore_override=True``); this class records them
    there instead of declaring them untyped (an empty list ``[]`` has no type and could not be
    declared at all), so that :func:`declare` declares each with its descriptor and warns about
    the ones no spec knows.
    """

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self.given_parameters: dict[str, Any] = {}
        self._collecting_given = True
        kwargs["automatically_declare_parameters_from_overrides"] = True
        try:
            super().__init__(node_name, **kwargs)
        finally:
            self._collecting_given = False

    def declare_parameters(self, namespace: str, parameters: Any, ignore_override: bool = False) -> Any:
        if getattr(self, "_collecting_given", False) and ignore_override:
            for name, value, *_ in parameters:
                self.given_parameters[f"{namespace}.{name}" if namespace else name] = value
            return []
        return super().declare_parameters(namespace, parameters, ignore_override)


def _given(node: Node, name: str) -> Any:
    """The value given for ``name`` at start (None for an empty list), or ``_MISSING``."""
    if name in BUILTIN:
        return _MISSING
    return getattr(node, "given_parameters", {}).get(name, _MISSING)


def _coerce(spec: Spec, value: Any) -> Any:
    """Integers given for floating-point parameters become floats (YAML ``1`` for ``1.0``)."""
    if spec.kind == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.kind == "float_list" and isinstance(value, list) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


def _of_kind(spec: Spec, value: Any) -> bool:
    """``value`` has the type of ``spec`` (its range aside)."""
    if spec.kind in ("int", "float"):
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, {"bool": bool, "str": str}.get(spec.kind, list))


def declare(node: Node, specs: Sequence[Spec], *, strict: bool = True,
            known: Iterable[str] | None = None) -> Values:
    """Declare ``specs`` on ``node``; returns the values. Raises :class:`ParameterError`.

    ``node`` is a :class:`ParameterNode`: a given value is checked against its spec (an integer
    for a floating-point parameter converted) and declared with the descriptor; one out of range
    or of the wrong type raises. With ``strict`` (default) a given name that is neither in
    ``specs`` nor in ``known`` is logged as a warning (a typo, or a parameter of a shared ``/**``
    file meant for another node) and ignored; the node starts.
    """
    values = Values()
    for spec in specs:
        value = _given(node, spec.name)
        if value is not _MISSING:
            if value is None and spec.kind in ("str_list", "float_list"):  # YAML []: no type
                value = []
            value = _coerce(spec, value)
            try:
                values[spec.name] = check_value(spec, value)
            except ConfigError as err:
                hint = "" if _of_kind(spec, value) else f" (a {type(value).__name__} was given)"
                raise ParameterError(f"parameter {spec.name!r}: got {value!r}{hint}; allowed: "
                                     f"{spec.describe_allowed()}") from err
            default: Any = values[spec.name]
        else:
            default = spec.default
        if isinstance(default, list) and not default:  # an empty list cannot carry its type
            default = (Parameter.Type.STRING_ARRAY if spec.kind == "str_list"
                       else Parameter.Type.DOUBLE_ARRAY)
        try:
            param = node.declare_parameter(spec.name, default, _untyped(descriptor(spec))
                                           if not isinstance(default, list | bool | int | float | str)
                                           else descriptor(spec), ignore_override=True)
        except ParameterException as err:
            kind = "" if isinstance(err, InvalidParameterValueException) else (
                f" (a {type(default).__name__} was given)")
            raise ParameterError(f"parameter {spec.name!r}: got {default!r}{kind}; allowed: "
                                 f"{spec.describe_allowed()}") from err
        value = [] if param.type_ == Parameter.Type.NOT_SET else param.value
        try:
            values[spec.name] = check_value(spec, value)
        except ConfigError as err:
            raise ParameterError(str(err)) from err
    if strict:
        _warn_unknown(node, {s.name for s in specs} | set(known or ()))
    return values


def _warn_unknown(node: Node, known: set[str]) -> None:
    """Warn about the given parameters no spec knows (they are not declared)."""
    names = [n for n in getattr(node, "given_parameters", {}) if n not in known and n not in BUILTIN
             and not n.startswith("qos_overrides.")]
    if not names:
        return
    hints = []
    for n in sorted(names):
        close = difflib.get_close_matches(n, known, n=1)
        hints.append(f"{n!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    log(node).warning(f"ignoring {len(hints)} parameter(s) node {node.get_name()!r} does not have: "
                      + ", ".join(hints))


class Guard:
    """Runtime validation of parameter sets: refuse with a reason, or apply."""

    def __init__(self, node: Node, specs: Sequence[Spec],
                 validate: Callable[[Mapping[str, Value]], None],
                 apply: Callable[[Mapping[str, Value]], None]) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._validate = validate
        self._apply = apply
        self.refused = 0
        self.last_refusal = ""
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _changes(self, params: Sequence[Parameter]) -> dict[str, Value]:
        return {p.name: plain(p.value) for p in params if p.name in self._specs}

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        try:
            changes = self._changes(params)
            if not changes:
                return SetParametersResult(successful=True)
            for name, value in changes.items():
                check_value(self._specs[name], value)
            self._validate(changes)
        except ConfigError as err:
            self.refused += 1
            self.last_refusal = str(err)
            log(self._node).warning(f"refused parameter change: {err}")
            return SetParametersResult(successful=False, reason=str(err))
        except Exception as err:  # a validator bug must not take the node down
            self.refused += 1
            self.last_refusal = f"{type(err).__name__}: {err}"
            log(self._node).error(f"parameter validation failed: {self.last_refusal}")
            return SetParametersResult(successful=False, reason=self.last_refusal)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        changes = self._changes(params)
        if not changes:
            return
        try:
            self._apply(changes)
            log(self._node).info("parameters changed: " + ", ".join(
                f"{k}={v!r}" for k, v in changes.items()))
        except Exception as err:
            log(self._node).error(f"applying parameters {sorted(changes)} failed: "
                                          f"{type(err).__name__}: {err}")
