"""``parachute-ros simulate``: one descent, CSV with a header of derived parameters, a plot."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from parachute_ros.cli.common import add_system_arguments, output_path, system_from_args
from parachute_ros.core.model.wind import WindOptions
from parachute_ros.core.simulation.analysis import summarize
from parachute_ros.core.simulation.io import write_csv
from parachute_ros.core.simulation.simulate import COLUMNS, SimulationOptions, SimulationResult, simulate
from parachute_ros.core.simulation.simulate3d import ALL_COLUMNS, Options3D, simulate3d


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s (default 60)")
    parser.add_argument("--altitude", type=float, default=1000.0, help="release altitude, m MSL (default 1000)")
    parser.add_argument("--initial-pitch-deg", type=float, default=10.0, help="tilt at release, deg (default 10)")
    parser.add_argument("--dt", type=float, default=0.01, help="output sample spacing, s (default 0.01)")
    parser.add_argument("--out", required=True, help="CSV file to write")
    parser.add_argument("--plot", help="PNG file with pitch, alpha, speeds and k against time")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")
    parser.add_argument("--through-tables", action="store_true",
                        help="keep integrating when |alpha| leaves the CN/CT tables (the system tumbled; by "
                             "default the run ends there with a note, since the tables hold their end values)")
    add_3d_arguments(parser)


def add_3d_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that select the 3-D model (any of them given; without, the planar model)."""
    g = parser.add_argument_group("3-D drop (any of these selects the axisymmetric 3-D model)")
    g.add_argument("--spin-rate-dps", type=float, help="spin about the store's upward axis at release, deg/s")
    g.add_argument("--coning-deg", type=float,
                   help="initial angle of the axis from the air-relative velocity out of the plane of the "
                        "initial tilt, deg")
    g.add_argument("--wind-mps", type=float, help="steady horizontal wind, m/s")
    g.add_argument("--wind-direction-deg", type=float, default=0.0,
                   help="direction the wind comes from, deg clockwise from north (default 0)")
    g.add_argument("--turbulence-mps", type=float,
                   help="turbulence rms per axis, m/s (first-order Gauss-Markov, a Dryden stand-in)")


def options3d_from(args: argparse.Namespace) -> Options3D | None:
    """The 3-D options of the command line, or None when none was given (planar model)."""
    given = (args.spin_rate_dps, args.coning_deg, args.wind_mps, args.turbulence_mps)
    if all(v is None for v in given):
        return None
    wind = WindOptions(speed_mps=args.wind_mps or 0.0, direction_deg=args.wind_direction_deg,
                       turbulence_mps=args.turbulence_mps or 0.0)
    return Options3D(spin_rate_dps=args.spin_rate_dps or 0.0, coning_deg=args.coning_deg or 0.0, wind=wind)


def header_lines(result: SimulationResult) -> list[str]:
    d = result.derived
    lines = [f"parachute_ros simulate: system {result.system.name!r}, apparent mass "
             f"{result.system.apparent_mass.label}, tau {result.system.time_lag_s:g} s",
             "units: SI, angles in rad; z positions from the model origin, positive towards the store"]
    lines.append("derived: " + ", ".join(f"{k}={v:.6g}" for k, v in d.as_dict().items()))
    lines.extend(result.notes)
    return lines


def plot(result: SimulationResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.t
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    axes[0].plot(t, [math.degrees(v) for v in result["theta"]], label="pitch θ")
    axes[0].plot(t, [math.degrees(v) for v in result["alpha"]], label="angle of attack α", alpha=0.7)
    axes[0].set_ylabel("deg")
    axes[1].plot(t, result["descent_rate"], label="descent rate")
    axes[1].plot(t, result["speed"], label="speed of O", alpha=0.7)
    axes[1].axhline(result.derived.V0, color="k", ls=":", label=f"V0 = {result.derived.V0:.2f} m/s")
    axes[1].set_ylabel("m/s")
    axes[2].plot(t, result["k11"], label="k11")
    axes[2].plot(t, result["k33"], label="k33")
    axes[2].set_ylabel("apparent mass coeff.")
    axes[3].plot(t, result["altitude"], label="altitude")
    axes[3].set_ylabel("m MSL")
    axes[3].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{result.system.name}: {result.system.apparent_mass.label}, τ = {result.system.time_lag_s:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    system = system_from_args(args)
    out = output_path(args.out, force=args.force, what="CSV")
    png = output_path(args.plot, force=args.force, what="plot") if args.plot else None
    opts = SimulationOptions(duration_s=args.duration, altitude_m=args.altitude,
                             initial_pitch_deg=args.initial_pitch_deg, output_dt_s=args.dt,
                             stop_beyond_tables=not args.through_tables)
    o3 = options3d_from(args)
    result = simulate(system, opts) if o3 is None else simulate3d(system, opts, o3)
    write_csv(out, result.columns, header_lines=header_lines(result), order=COLUMNS if o3 is None else ALL_COLUMNS)
    s = summarize(result)
    print(s.table())
    for note in result.notes:
        print(f"note: {note}")
    print(f"wrote {out}")
    if png is not None:
        plot(result, png)
        print(f"wrote {png}")
    return 0
