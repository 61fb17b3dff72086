"""Writing time series to CSV with a commented header; strict JSON (``null`` for NaN/inf)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray


def write_csv(path: Path, columns: Mapping[str, NDArray[np.float64]], *,
              header_lines: Sequence[str] = (), order: Sequence[str] | None = None) -> None:
    """Write equal-length columns; ``header_lines`` become ``# `` comments above the header."""
    names = list(order) if order is not None else list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with path.open("w") as fh:
        for line in header_lines:
            fh.write(f"# {line}\n")
        fh.write(",".join(names) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.10g")


def read_csv(path: Path) -> dict[str, NDArray[np.float64]]:
    """Read a CSV written by :func:`write_csv` into columns."""
    with path.open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (also numpy scalars and arrays) as None, numpy
    numbers as Python numbers, tuples as lists: what :func:`strict_dumps` can write."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def strict_dumps(value: Any, *, indent: int | None = None) -> str:
    """JSON text that strict parsers accept: NaN/inf written as ``null`` (never a bare NaN)."""
    return json.dumps(json_safe(value), indent=indent, allow_nan=False)
