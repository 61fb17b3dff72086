"""The campaign table on disk (Parquet, or CSV without pyarrow), its printed form and its plots.

``campaign.parquet`` has the columns of :data:`.rows.COLUMNS` (strings, int64 counts, float64
figures, NaN / null where a figure does not apply). Without ``pyarrow`` the same table is
written as ``campaign.csv``. :func:`read_table` reads either back as a list of row mappings.
Plots (``plots/``): ``descent_rate.png``, the distribution across drops of each phase's median
descent rate and of its equivalent sea-level rate; ``damping_ratio.png``, the damping ratio of
the oscillatory pitch mode of each phase's system at its mean altitude (one bar per phase, a
histogram beyond 30 phases).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from parachute_ros.campaign.rows import COLUMNS, INTEGER, TEXT
from parachute_ros.core.simulation.analysis import format_table


def have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def write_table(rows: list[dict[str, Any]], out_dir: Path, *, parquet: bool | None = None) -> Path:
    """``campaign.parquet`` (``parquet`` None: when pyarrow is importable) or ``campaign.csv``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if parquet if parquet is not None else have_pyarrow():
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {c: pa.string() if c in TEXT else pa.int64() if c in INTEGER else pa.float64() for c in COLUMNS}
        schema = pa.schema([(c, types[c]) for c in COLUMNS])
        table = pa.table({c: pa.array([r[c] for r in rows], type=types[c]) for c in COLUMNS}, schema=schema)
        path = out_dir / "campaign.parquet"
        pq.write_table(table, path)
        return path
    path = out_dir / "campaign.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(["" if r[c] is None else repr(r[c]) if isinstance(r[c], float) else r[c] for c in COLUMNS])
    return path


def read_table(path: Path) -> list[dict[str, Any]]:
    """The rows of a table written by :func:`write_table`."""
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return list(pq.read_table(path).to_pylist())
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        out.append({c: r[c] if c in TEXT else (None if r[c] == "" else int(r[c])) if c in INTEGER
                    else float(r[c]) for c in COLUMNS})
    return out


MAX_BARS = 30  # damping_ratio.png: one bar per phase up to this many, else a histogram
PRINTED = (("bag", "bag"), ("phase", "phase"), ("descent_rate_median_mps", "descent m/s"),
           ("sea_level_descent_rate_median_mps", "sea-level m/s"), ("tilt_rms_deg", "tilt rms deg"),
           ("alpha_std_deg", "alpha std deg"), ("nees_in_band", "NEES in band"),
           ("nis_in_band_baro", "baro NIS in band"), ("resets", "resets"), ("damping_ratio", "damping ratio"),
           ("error", "error"))


def printed_table(rows: list[dict[str, Any]]) -> str:
    """The fixed-width table the command prints (a selection of the columns)."""
    out: list[dict[str, float | str]] = []
    for r in rows:
        line: dict[str, float | str] = {}
        for key, title in PRINTED:
            v = r[key]
            if key == "bag":
                v = Path(str(v)).name or str(v)
            elif key == "error":
                v = str(v)[:60]
            line[title] = math.nan if v is None else v
        out.append(line)
    return format_table(out)


def plot_summary(rows: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    """The two summary plots of the module docstring (rows without an error)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if not r["error"]]
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, ax = plt.subplots(figsize=(8, 4))
    for key, label in (("descent_rate_median_mps", "descent rate (median per phase)"),
                       ("sea_level_descent_rate_median_mps", "equivalent sea-level rate V·√(ρ/ρ₀)")):
        v = [r[key] for r in ok if math.isfinite(r[key])]
        if v:
            ax.hist(v, bins=max(5, min(30, len(v))), alpha=0.6, label=f"{label}, n = {len(v)}")
    ax.set_xlabel("rate of descent [m/s]")
    ax.set_ylabel("phases")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("descent rate across drops")
    fig.tight_layout()
    paths.append(out_dir / "descent_rate.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4))
    named = [(f"{Path(str(r['bag'])).name}:{r['phase']}", r["damping_ratio"]) for r in ok
             if math.isfinite(r["damping_ratio"])]
    if len(named) > MAX_BARS:  # many drops: their distribution
        ax.hist([v for _, v in named], bins=30, color="C0")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel("damping ratio ζ of the pitch mode [-]")
        ax.set_ylabel("phases")
    else:
        if named:
            ax.bar(range(len(named)), [v for _, v in named], color="C0")
            ax.set_xticks(range(len(named)), [n for n, _ in named], rotation=60, ha="right", fontsize=7)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel("damping ratio ζ of the pitch mode [-]")
    ax.grid(True, alpha=0.3)
    ax.set_title("damping ratio at each phase's mean altitude (ζ < 0: a growing oscillation)")
    fig.tight_layout()
    paths.append(out_dir / "damping_ratio.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths
