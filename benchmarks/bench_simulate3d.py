"""Benchmark: 120 s descents of the 3-D model with variable apparent mass and time lag (<= 1 s each).

    .venv/bin/python benchmarks/bench_simulate3d.py            # the cases below, 120 s each
    .venv/bin/python benchmarks/bench_simulate3d.py --smoke    # 10 s, one repeat (CI smoke path)
    .venv/bin/python benchmarks/bench_simulate3d.py --planar   # also the planar model on the same cases

Prints the first call (numba compilation or cache load) and the median of repeated calls, wall
time and the process's CPU time (on a shared machine the wall time includes waiting for a core):

* ``cruciform_4to1`` with the variable apparent-mass table, tau = 0.3 s, spin 360 deg/s,
  coning 15 deg, 5 m/s wind and 1 m/s turbulence (the requested case, full 120 s);
* ``default`` (hemispherical, table) with tau = 0.1 s, spin 90 deg/s, coning 15 deg, 5 m/s wind;
* ``cruciform_4to1`` as above from a planar release (no spin, no coning, no wind), where
  ``--planar`` times the planar model for comparison.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

TABLE = {"apparent_mass.model": "table", "apparent_mass.preset": None}
CASES = [  # (system, overrides, tau s, spin deg/s, coning deg, wind m/s, turbulence m/s)
    ("cruciform_4to1", TABLE, 0.3, 360.0, 15.0, 5.0, 1.0),
    ("default", {}, 0.1, 90.0, 15.0, 5.0, 0.0),
    ("cruciform_4to1", TABLE, 0.3, 0.0, 0.0, 0.0, 0.0),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="s (default 120)")
    ap.add_argument("--altitude", type=float, default=1500.0, help="release altitude, m (default 1500)")
    ap.add_argument("--repeat", type=int, default=5, help="timed calls after the first (default 5)")
    ap.add_argument("--smoke", action="store_true", help="10 s runs, one timed call (a quick check)")
    ap.add_argument("--planar", action="store_true", help="also time the planar model on each case")
    args = ap.parse_args()
    duration, repeat = (10.0, 1) if args.smoke else (args.duration, args.repeat)

    from parachute_ros.core import jit
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.model.wind import WindOptions
    from parachute_ros.core.simulation.dop853_3d import integrate3
    from parachute_ros.core.simulation.simulate import SimulationOptions, simulate
    from parachute_ros.core.simulation.simulate3d import Options3D, simulate3d

    print(f"numba available: {jit.AVAILABLE}; {duration:g} s from {args.altitude:g} m, 10 deg initial pitch")
    first_done = False
    for name, overrides, tau, spin, coning, wind, turb in CASES:
        system = load_system(name, overrides=overrides)
        opts = SimulationOptions(duration_s=duration, altitude_m=args.altitude, initial_pitch_deg=10.0,
                                 time_lag_s=tau)
        o3 = Options3D(spin_rate_dps=spin, coning_deg=coning,
                       wind=WindOptions(speed_mps=wind, turbulence_mps=turb, direction_deg=250.0))
        if not first_done:
            t = time.perf_counter()
            simulate3d(system, opts, o3)
            first = time.perf_counter() - t
            hits, misses = jit.compile_stats(integrate3)
            how = "compiled now" if misses else "loaded from the numba cache" if hits else "?"
            print(f"first call (includes numba: {how}): {first:.3f} s")
            first_done = True
        labels = ["3-D"] + (["planar"] if args.planar and spin == coning == wind == turb == 0.0 else [])
        for label in labels:
            times, cpu = [], []
            for _ in range(repeat):
                t, c = time.perf_counter(), time.process_time()
                result = simulate3d(system, opts, o3) if label == "3-D" else simulate(system, opts)
                times.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
            med = statistics.median(times)
            n = result.rhs_evaluations
            end = f"ended at t = {float(result.t[-1]):.1f} s" + (" (ground)" if result.hit_ground else "")
            print(f"{label} {name} ({system.apparent_mass.label}), tau {tau:g} s, spin {spin:g} deg/s, coning "
                  f"{coning:g} deg, wind {wind:g} m/s, turbulence {turb:g} m/s: median {med:.4f} s over "
                  f"{len(times)} calls (CPU time of this process: median {statistics.median(cpu):.4f} s, "
                  f"min {min(cpu):.4f} s); {end}; {n} RHS evaluations, {1e6 * med / n:.2f} us each")
    return 0


if __name__ == "__main__":
    sys.exit(main())
