"""``parachute-ros sweep``: parametric studies, one plot and one table row per varied value.

    parachute-ros sweep --system hemispherical --vary store.mass_kg=40,60,80 \\
        --vary lines.length_m=4,6,8 --vary altitude=0,3000,5000 --out sweep_out

Each ``--vary`` is one study (every other parameter at its base value). Per study the plot
``<key>.png`` shows pitch angle and descent speed against time for each value; the table of
steady descent speed, oscillation period and logarithmic decrement per value is printed and
written to ``summary.csv`` and ``summary.json`` in ``--out``. Exit status 1 when a run failed
(the failure is in the table).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from parachute_ros.cli.common import add_system_arguments, output_path
from parachute_ros.core import jit
from parachute_ros.core.simulation.analysis import format_table
from parachute_ros.core.simulation.simulate import SimulationOptions
from parachute_ros.core.simulation.sweep import (
    PSEUDO_KEYS,
    CaseResult,
    parse_vary,
    plan,
    run_cases,
    write_json,
    write_rows_csv,
)

TABLE_KEYS = ("study", "value", "steady_descent_mps", "period_s", "log_decrement",
              "damping_ratio", "final_amplitude_deg", "status")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser)
    parser.add_argument("--vary", action="append", default=[], metavar="dotted.key=v1,v2,...",
                        help="one study: a system key (as --set) or "
                             f"{'/'.join(PSEUDO_KEYS)} with comma-separated values (repeatable)")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s (default 60)")
    parser.add_argument("--altitude", type=float, default=1000.0, help="release altitude, m MSL (default 1000)")
    parser.add_argument("--initial-pitch-deg", type=float, default=10.0, help="tilt at release, deg (default 10)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default 1 with numba, else up to 2)")
    parser.add_argument("--out", help="directory for <key>.png, summary.csv and summary.json")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")


NAMES = {"store.mass_kg": ("store mass", "kg"), "lines.length_m": ("line length L", "m"),
         "canopy.diameter_m": ("canopy diameter D", "m"), "time_lag.tau_s": ("time lag τ", "s"),
         "altitude": ("altitude", "m"), "initial_pitch_deg": ("initial pitch", "°"),
         "apparent_mass.model": ("apparent mass", "")}


def _label(r: CaseResult) -> str:
    name, unit = NAMES.get(r.case.study, (r.case.study, ""))
    text = f"{name} = {r.case.label}{(' ' + unit) if unit and unit != '°' else unit}"
    if r.case.study.startswith("apparent_mass") and r.am_label:
        text += f" ({r.am_label})"
    return text


def plot_study(results: Sequence[CaseResult], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_p, ax_v) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for r in results:
        label = _label(r)
        if not r.ok:
            ax_p.plot([], [], label=f"{label} (failed)")
            continue
        if r.status != "ok":
            label += f" ({r.status})"
        line, = ax_p.plot(r.t, [math.degrees(v) for v in r.theta], lw=1.2, label=label)
        ax_v.plot(r.t, r.descent_rate, lw=1.2, color=line.get_color())
    ax_p.set_ylabel("pitch angle θ [deg]")
    ax_v.set_ylabel("descent speed [m/s]")
    ax_v.set_xlabel("t [s]")
    for ax in (ax_p, ax_v):
        ax.grid(True, alpha=0.3)
    # legend in a row above the curves, so that it never hides an oscillation
    ax_p.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=min(3, len(results)),
                fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    studies = [parse_vary(v) for v in args.vary]
    # a run whose angle of attack leaves the CN/CT tables (the system tumbled) ends there and
    # is flagged in the table: beyond the tables the model has no aerodynamics
    opts = SimulationOptions(duration_s=args.duration, altitude_m=args.altitude,
                             initial_pitch_deg=args.initial_pitch_deg, stop_beyond_tables=True)
    cases = plan(args.system, studies, opts, base_overrides=list(args.overrides))
    out_dir = Path(args.out) if args.out else None
    paths: dict[str, Path] = {}
    if out_dir is not None:
        names = [f"{s.key}.png" for s in studies] + ["summary.csv", "summary.json"]
        paths = {n: output_path(out_dir / n, force=args.force, what="output") for n in names}
    jobs = args.jobs if args.jobs is not None else (1 if jit.AVAILABLE else min(2, os.cpu_count() or 1))

    from tqdm import tqdm

    with tqdm(total=len(cases), desc="sweep", unit="run", disable=None, file=sys.stderr) as bar:
        results = run_cases(cases, jobs=max(1, jobs), progress=lambda _r: bar.update(1))
    rows = [r.row() for r in results]
    print(f"system {args.system!r}, {args.duration:g} s from {args.altitude:g} m, "
          f"{args.initial_pitch_deg:g} deg initial pitch"
          + (f", base overrides {list(args.overrides)}" if args.overrides else ""))
    print(format_table([{k: r[k] for k in TABLE_KEYS} for r in rows]))
    if out_dir is not None:
        for s in studies:
            sel = [r for r in results if r.case.study == s.key]
            title = (f"{args.system}: {s.key} varied; {args.duration:g} s from {args.altitude:g} m, "
                     f"{args.initial_pitch_deg:g}° initial pitch")
            plot_study(sel, paths[f"{s.key}.png"], title)
        write_rows_csv(paths["summary.csv"], rows)
        meta = {"system": args.system, "overrides": list(args.overrides),
                "duration_s": args.duration, "altitude_m": args.altitude,
                "initial_pitch_deg": args.initial_pitch_deg,
                "engine": results[0].engine if results else "",
                "steady_descent": "mean descent rate over the last 20% of the run",
                "period_and_decrement": "successive maxima of theta after t = 2 s (median)"}
        write_json(paths["summary.json"], rows, meta)
        print(f"wrote {', '.join(str(p) for p in paths.values())}")
    failed = [r for r in results if not r.ok]
    for r in failed:
        print(f"parachute-ros sweep: --vary {r.case.study}={r.case.label}: {r.status}", file=sys.stderr)
    return 1 if failed else 0
