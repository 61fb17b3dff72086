"""ROS 2 messages as JSON objects for a Foxglove WebSocket channel (``foxglove_server``).

:func:`to_json` maps an rclpy message to plain JSON types field by field, in the message's own
field names, so that a Foxglove path means the same on the dashboard as on foxglove_bridge or a
recorded MCAP (``/estimate/altitude.vector.x``). Two adjustments to Foxglove's JSON conventions:
a ``builtin_interfaces/Time`` or ``Duration`` becomes ``{"sec", "nsec"}`` (the field Foxglove reads
for "header stamp" timestamps), and ``byte``/``uint8`` fields (e.g. ``DiagnosticStatus.level``)
become integers. Floats are passed as Python floats: JSON keeps every bit (``repr`` round trip).
:func:`json_schema` describes the same shape as a JSON Schema (draft 2020-12) from a
default-constructed message.
"""

from __future__ import annotations

import math
from typing import Any

_TIME_TYPES = ("builtin_interfaces.msg._time.Time", "builtin_interfaces.msg._duration.Duration")


def _is_time(value: Any) -> bool:
    t = type(value)
    return f"{t.__module__}.{t.__qualname__}" in _TIME_TYPES


def _is_message(value: Any) -> bool:
    return hasattr(type(value), "get_fields_and_field_types")


def _number(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None  # JSON has no NaN/inf


def to_json(value: Any) -> Any:
    """A message (or field value) as JSON-compatible Python objects."""
    if _is_time(value):
        return {"sec": int(value.sec), "nsec": int(value.nanosec)}
    if _is_message(value):
        return {name: to_json(getattr(value, name)) for name in type(value).get_fields_and_field_types()}
    if isinstance(value, bytes | bytearray):
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return _number(value)
    if hasattr(value, "tolist"):  # numpy arrays of the fixed-size array fields
        return [to_json(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    return str(value)


def _schema_of(value: Any) -> dict[str, Any]:
    if _is_time(value):
        return {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
    if _is_message(value):
        return {"type": "object",
                "properties": {n: _schema_of(getattr(value, n)) for n in type(value).get_fields_and_field_types()}}
    if isinstance(value, bytes | bytearray):
        return {"type": "integer"} if len(value) == 1 else {"type": "array", "items": {"type": "integer"}}
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return {"type": "integer"}
    if isinstance(value, float):
        return {"type": "number"}
    if isinstance(value, str):
        return {"type": "string"}
    if hasattr(value, "tolist") or isinstance(value, list | tuple):
        items = value.tolist() if hasattr(value, "tolist") else list(value)
        return {"type": "array", "items": _schema_of(items[0]) if items else {}}
    return {}


def json_schema(msg_class: type) -> dict[str, Any]:
    """JSON Schema of :func:`to_json` of messages of ``msg_class`` (sequences of messages, empty
    in a default message, get an open item schema)."""
    out = _schema_of(msg_class())
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return out


def stamp_ns(msg: Any) -> int | None:
    """``header.stamp`` of a message in ns, or None without a header (or an unset stamp)."""
    header = getattr(msg, "header", None)
    if header is None:
        return None
    ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return ns if ns > 0 else None
