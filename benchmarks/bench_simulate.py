"""Benchmark: 120 s descents with variable apparent mass and time lag (issue 7: <= 1 s each).

    .venv/bin/python benchmarks/bench_simulate.py            # compiled engine (numba)
    .venv/bin/python benchmarks/bench_simulate.py --cold     # force a fresh numba compilation
    .venv/bin/python benchmarks/bench_simulate.py --numpy    # also time the NumPy/SciPy engine
    .venv/bin/python benchmarks/bench_simulate.py --smoke    # 5 s descents, one timed call (CI)

Prints the time of the first call (numba compilation, or loading the compiled code from its
cache) and the median of repeated calls for each case:

* ``default`` (hemispherical canopy, variable apparent-mass table) with tau = 0.3 s -- the
  requested case; with the shipped assumed CN table this system tumbles and reaches the ground
  after about 25 s, so the simulated time is shorter than 120 s;
* ``default`` with tau = 0.1 s, which settles into a limit cycle and descends the full 120 s;
* ``cruciform_4to1`` with the variable table and tau = 0.3 s, full 120 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

CASES = [
    ("default", {}, 0.3),
    ("default", {}, 0.1),
    ("cruciform_4to1", {"apparent_mass.model": "table", "apparent_mass.preset": None}, 0.3),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="s (default 120)")
    ap.add_argument("--altitude", type=float, default=1500.0, help="release altitude, m (default 1500)")
    ap.add_argument("--repeat", type=int, default=5, help="timed calls after the first (default 5)")
    ap.add_argument("--cold", action="store_true", help="compile into an empty numba cache")
    ap.add_argument("--numpy", action="store_true", help="also time the NumPy engine (slow, once)")
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.duration, args.repeat = min(args.duration, 5.0), 1
    if args.cold:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba-cold-")

    from parachute_ros.core import jit
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.simulation import dop853
    from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

    print(f"numba available: {jit.AVAILABLE}; {args.duration:g} s from {args.altitude:g} m, "
          "10 deg initial pitch")
    engines = (["compiled"] if jit.AVAILABLE else []) + (["numpy"] if args.numpy or not jit.AVAILABLE else [])
    first_done = False
    for name, overrides, tau in CASES:
        system = load_system(name, overrides=overrides)
        for engine in engines:
            opts = SimulationOptions(duration_s=args.duration, altitude_m=args.altitude,
                                     initial_pitch_deg=10.0, time_lag_s=tau, engine=engine)
            head = f"{name} ({system.apparent_mass.label}), tau {tau:g} s, {engine}"
            if engine == "compiled" and not first_done:
                t = time.perf_counter()
                simulate(system, opts)
                first = time.perf_counter() - t
                hits, misses = jit.compile_stats(dop853.integrate)
                how = "compiled now" if misses else "loaded from the numba cache" if hits else "?"
                print(f"first call (includes numba: {how}): {first:.3f} s")
                first_done = True
            times = []
            for _ in range(args.repeat if engine == "compiled" else 1):
                t = time.perf_counter()
                result = simulate(system, opts)
                times.append(time.perf_counter() - t)
            med = statistics.median(times)
            n = result.rhs_evaluations
            end = f"ended at t = {float(result.t[-1]):.1f} s" + (" (ground)" if result.hit_ground else "")
            print(f"{head}: median {med:.4f} s over {len(times)} calls; {end}; {n} RHS evaluations, "
                  f"{1e6 * med / n:.2f} us each incl. integrator and output")
    return 0


if __name__ == "__main__":
    sys.exit(main())
