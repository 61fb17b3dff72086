"""Benchmark: cubic roots over a (k33, CN_alpha) grid of 100,000 points (issue 7 target <= 1 s).

    .venv/bin/python benchmarks/bench_stability.py [--system cruciform_2to1] [--points 100000] [--smoke]

Times :func:`parachute_ros.core.stability.cubic.sweep_k33_cn_alpha` (batched companion matrices,
``numpy.linalg.eigvals``) and the scalar path (section-5 table, ``numpy.roots``) on a sample of the
grid, and prints the largest difference between the two.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="cruciform_2to1", help="preset or YAML (default: cruciform_2to1)")
    ap.add_argument("--points", type=int, default=100_000, help="grid points (default 100000)")
    ap.add_argument("--repeat", type=int, default=5, help="timed calls (default 5)")
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.points, args.repeat = min(args.points, 2000), 1

    import numpy as np

    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.stability.cubic import sweep_k33_cn_alpha
    from parachute_ros.core.stability.margins import PaperCubic

    side = math.ceil(math.sqrt(args.points))
    k33 = np.linspace(1.0, 3.0, side)
    cn = np.linspace(0.0, 3.0, math.ceil(args.points / side))
    system = load_system(args.system)
    d = system.derived()
    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        roots = sweep_k33_cn_alpha(d, k33, cn)
        times.append(time.perf_counter() - t)
    n = roots.shape[0] * roots.shape[1]
    print(f"system {system.name!r}: {n} points ({k33.size} k33 x {cn.size} CN_alpha)")
    print(f"vectorised: best {min(times):.3f} s, median {statistics.median(times):.3f} s "
          f"({1e6 * min(times) / n:.2f} us/point)")
    rng = np.random.default_rng(0)
    worst = 0.0
    t = time.perf_counter()
    picks = [(int(rng.integers(k33.size)), int(rng.integers(cn.size))) for _ in range(20 if args.smoke else 200)]
    for i, j in picks:
        dk = load_system(args.system, overrides={"apparent_mass.k33": float(k33[i])}).derived()
        scalar = PaperCubic.from_derived(dk, cn_alpha=float(cn[j])).roots()
        diff = np.abs(np.sort_complex(roots[i, j]) - np.sort_complex(scalar))
        worst = max(worst, float(np.max(diff)) / (1.0 + float(np.max(np.abs(scalar)))))
    per = (time.perf_counter() - t) / len(picks)
    print(f"scalar path (load + table + numpy.roots): {1e3 * per:.2f} ms/point; "
          f"largest relative difference on {len(picks)} samples: {worst:.2e}")
    return 0 if worst < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
