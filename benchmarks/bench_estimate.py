"""Benchmark: offline ``parachute-ros estimate`` of a 300 s bag (400 Hz IMU + 50 Hz baro).

    .venv/bin/python benchmarks/bench_estimate.py              # 300 s bag (issue 7 case)
    .venv/bin/python benchmarks/bench_estimate.py --duration 60
    .venv/bin/python benchmarks/bench_estimate.py --smoke       # 5 s bag (CI)

Writes a synthetic bag with ``parachute-ros make-bag`` (default system, consumer sensors, not
timed as part of the estimate), then times the ``estimate`` command end to end as a separate
process (interpreter start, imports, numba cache load, reading and decoding the bag, the UKF and
the baseline filter over every sample, CSV + summary; with and without the MCAP output; plots
off) and reads its peak RSS from the kernel (``wait4`` rusage). Printed as x real time
(target >= 100x). Then, in process: the split between reading the bag and the filter loop, the
peak Python allocation (tracemalloc) of each, the per-sample cost of the filter (runs of
samples in one compiled call, core/estimation/stream.py), and a cProfile
of the filter loop (where the time goes).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CLI = [sys.executable, "-m", "parachute_ros.cli.main"]


def timed_child(cmd: list[str]) -> tuple[float, float]:
    """(wall s, peak RSS MiB) of a child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{err}")
    return wall, usage.ru_maxrss / 1024.0


def in_process(bag: Path, duration: float) -> None:
    from parachute_ros.bag.reader import read_series, read_truth
    from parachute_ros.core.estimation.config import EstimatorConfig
    from parachute_ros.core.evaluation.offline import run_offline, summarize
    from parachute_ros.core.model.system import load_system

    system = load_system("default")
    tracemalloc.start()
    t0 = time.perf_counter()
    series = read_series(bag)
    t_read = time.perf_counter() - t0
    _, peak_read = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    k = len(series)
    print(f"\nin process: read_series {t_read:.2f} s for {k} samples"
          f" ({t_read / k * 1e6:.1f} us/sample), peak Python allocation {peak_read / 2**20:.0f} MiB")
    cfg = EstimatorConfig.defaults()
    run_offline(series.part(0, 200), system, cfg)  # load the compiled code
    t0 = time.perf_counter()
    res = run_offline(series, system, cfg)
    dt = time.perf_counter() - t0
    print(f"  run_offline {dt:7.2f} s for {k} samples ({dt / k * 1e6:6.1f} us/sample, UKF +"
          f" baseline) = {duration / dt:6.1f} x real time")
    t0 = time.perf_counter()
    truth = read_truth(bag)
    summarize(res, truth)
    print(f"  read_truth + summarize: {time.perf_counter() - t0:.2f} s")
    cfg = EstimatorConfig.defaults()
    tracemalloc.start()
    run_offline(series, system, cfg)
    _, peak_run = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"  peak Python allocation of run_offline over {k} samples: {peak_run / 2**20:.0f} MiB;"
          f" peak RSS of this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"
          " MiB")
    prof = cProfile.Profile()
    prof.enable()
    run_offline(series, system, cfg)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(12)
    lines = [ln for ln in out.getvalue().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if "ncalls" in ln)
    print(f"cProfile of run_offline over {k} samples (tottime order):")
    for ln in lines[start - 1:start + 13]:
        print("  " + ln.replace(str(ROOT) + "/", ""))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=300.0, help="bag length, s")
    ap.add_argument("--bag", type=Path, help="use this bag instead of writing one")
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.duration = min(args.duration, 5.0)
    with tempfile.TemporaryDirectory() as tmp:
        bag = args.bag
        if bag is None:
            bag = Path(tmp) / "bag"
            wall, rss = timed_child([*CLI, "make-bag", "--out", str(bag), "--duration",
                                     str(args.duration), "--altitude", "4000", "--imu-rate",
                                     "400", "--baro-rate", "50"])
            print(f"make-bag {args.duration:.0f} s at 400 Hz IMU + 50 Hz baro: {wall:.1f} s"
                  f" (not part of the figures below)")
        size = sum(f.stat().st_size for f in Path(bag).rglob("*") if f.is_file())
        print(f"bag: {size / 2**20:.1f} MiB")
        print("\nparachute-ros estimate, end to end (separate process, plots off)")
        print(f"{'variant':26s} {'wall s':>7s} {'x real time':>11s} {'peak RSS MiB':>12s}")
        for label, extra in (("CSV + summary (--no-mcap)", ["--no-mcap"]),
                             ("CSV + summary + MCAP", [])):
            out = Path(tmp) / f"out{len(extra)}"
            wall, rss = timed_child([*CLI, "estimate", str(bag), "--out", str(out),
                                     "--no-plots", "--force", *extra])
            print(f"{label:26s} {wall:7.1f} {args.duration / wall:11.1f} {rss:12.0f}")
        print("target: >= 100x real time end to end")
        in_process(Path(bag), args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())
