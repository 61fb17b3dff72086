"""Reading logger CSV files into named columns (shared by the AltOS and generic importers).

Fields are stripped of padding; a header line may start with ``#`` (AltOS does that); repeated
column names get a suffix ``_2``, ``_3``... (AltOS has two ``altitude`` columns: barometric and
GPS). Errors name the file, the line and the column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.errors import BagError


@dataclass
class CsvTable:
    path: Path
    names: list[str]
    rows: list[list[str]]  # stripped fields, one list per data line
    lines: list[int]  # 1-based line number of each row in the file

    def has(self, name: str) -> bool:
        return name in self.names

    def index(self, name: str) -> int:
        if name not in self.names:
            raise BagError(f"{self.path}: no column {name!r}; columns are {self.names}")
        return self.names.index(name)

    def text(self, name: str) -> list[str]:
        i = self.index(name)
        return [r[i] for r in self.rows]

    def numbers(self, name: str, *, missing: float | None = None) -> NDArray[np.float64]:
        """Column as floats; empty fields and ``missing`` become NaN; bad text raises naming the line."""
        i = self.index(name)
        out = np.empty(len(self.rows))
        for k, row in enumerate(self.rows):
            field = row[i]
            if field == "":
                out[k] = math.nan
                continue
            try:
                out[k] = float(field)
            except ValueError as err:
                raise BagError(f"{self.path}:{self.lines[k]}: column {name!r}: {field!r} is not a number") from err
        if missing is not None:
            out[out == missing] = math.nan
        return out

    def select(self, keep: NDArray[np.intp]) -> CsvTable:
        return CsvTable(self.path, self.names, [self.rows[i] for i in keep], [self.lines[i] for i in keep])


def read_csv_table(path: str | Path, *, delimiter: str | None = None, comment: str | None = None,
                   skip_rows: int = 0) -> CsvTable:
    """Header + data rows of a CSV file (``delimiter`` None: sniffed among , ; tab)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError as err:
        raise BagError(f"{str(p)!r}: no such file") from err
    except OSError as err:
        raise BagError(f"{str(p)!r}: cannot read ({err.strerror})") from err
    lines = text.splitlines()[skip_rows:]
    numbered = [(n + 1 + skip_rows, line) for n, line in enumerate(lines) if line.strip()]
    if comment:
        kept: list[tuple[int, str]] = []
        last_comment: tuple[int, str] | None = None
        for n, line in numbered:
            if line.lstrip().startswith(comment):
                if not kept:
                    last_comment = (n, line.lstrip()[len(comment):])
                continue
            kept.append((n, line))
        # AltOS style: the header is the commented line right before data that starts with a number
        if kept and last_comment is not None and _is_number(kept[0][1].split(delimiter or ",")[0]):
            kept.insert(0, last_comment)
        numbered = kept
    if not numbered:
        raise BagError(f"{p}: the file is empty")
    if delimiter is None:
        sample = numbered[0][1]
        delimiter = max((",", ";", "\t"), key=sample.count)
    parsed = list(csv.reader([line for _, line in numbered], delimiter=delimiter))
    names = _unique([h.strip().lstrip("#").strip() for h in parsed[0]])
    rows, row_lines = [], []
    for (n, _), fields in zip(numbered[1:], parsed[1:], strict=True):
        if len(fields) != len(names):
            raise BagError(f"{p}:{n}: {len(fields)} fields, the header has {len(names)}")
        rows.append([f.strip() for f in fields])
        row_lines.append(n)
    if not rows:
        raise BagError(f"{p}: no data rows after the header")
    return CsvTable(p, names, rows, row_lines)


def _is_number(text: str) -> bool:
    try:
        float(text.strip())
    except ValueError:
        return False
    return True


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return out
