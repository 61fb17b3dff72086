"""Campaign speed-up: 8 sample bags on a 2-worker LocalCluster against the same tasks run serially.

The 8 bags are the committed synthetic sample bags (``bags/hemispherical_drop``,
``bags/cruciform_4to1_drop``: 60 s at 400 Hz + 50 Hz, about 27,000 estimates each), each
listed four times under its own path (copies in a temporary directory), so every task is one
full ``estimate`` of a sample bag. Serial: :func:`parachute_ros.campaign.rows.run_bag` in a loop
in this process. Cluster: :func:`parachute_ros.campaign.runner.run_campaign` on
``open_client(workers=2)``, timed from submission to the last row (the cluster's start-up, a few
seconds, is printed separately); both after untimed warm-up tasks in every process (the numba
kernels loaded from the cache; three rounds, see :func:`_warm`), and the tables are checked to be
identical. The serial runs take place while no cluster is up (a local cluster's scheduler runs
in this process and would share its interpreter). The machine's load average
is printed with the figures: on a shared machine the speed-up is bounded by the cores free (with
Linux's autogroup scheduling a session's processes share one fair share of the CPUs, so extra
worker processes gain nothing while other sessions keep the cores busy). The serial CPU time over
the busiest worker's CPU time during the campaign is printed as well: the speed-up the tasks would
have with a free core per worker.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_campaign.py [--smoke] [--workers 2]

Each timing is repeated ``--repeats`` times (serial and cluster interleaved, fresh output
folders) and the best of each is compared, as ``timeit`` does: on a shared virtual machine the
same task's time varies by tens of per cent from run to run, and the best run is the one least
disturbed. Every run's figures are printed too.

``--smoke``: two copies of the small real bag ``bags/prometheus_telemetrum`` (seconds), one repeat.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from parachute_ros.campaign.cluster import open_client
from parachute_ros.campaign.manifest import BagSpec, parse_manifest
from parachute_ros.campaign.rows import run_bag
from parachute_ros.campaign.runner import run_campaign

ROOT = Path(__file__).resolve().parents[1]


def _warm(specs: list[BagSpec], rounds: int = 3) -> float:
    """Untimed tasks, ``rounds`` per kind of bag: the first loads the compiled kernels, and a
    process's second and third runs of the same bag are still measurably slower than later ones."""
    t = time.perf_counter()
    for _ in range(rounds):
        for spec in specs:
            run_bag(spec)
    return time.perf_counter() - t


def _cpu() -> float:
    return time.process_time()


def _same(a: list[dict[str, object]], b: list[dict[str, object]]) -> bool:
    def eq(x: object, y: object) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return len(a) == len(b) and all(eq(ra[k], rb[k]) for ra, rb in zip(a, b, strict=True) for k in ra)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--smoke", action="store_true", help="two small bags, seconds")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=None, help="timed runs of each (default 3; 1 with --smoke)")
    args = ap.parse_args()
    repeats = args.repeats or (1 if args.smoke else 3)
    if args.smoke:
        sources = [("prometheus_telemetrum", {"system": "prometheus_main", "mode": "baro_only"})] * 2
    else:
        sources = [("hemispherical_drop", {"system": "default"}),
                   ("cruciform_4to1_drop", {"system": "cruciform_4to1"})] * 4
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        root = Path(tmp)
        entries = []
        for i, (name, settings) in enumerate(sources):
            shutil.copytree(ROOT / "bags" / name, root / f"{i}_{name}")
            entries.append({"path": f"{i}_{name}", **settings})
        bags = parse_manifest({"bags": entries}, root=root)
        load0 = os.getloadavg()
        kinds = bags[: len({n for n, _ in sources})]
        _warm(kinds)
        serial_runs, cluster_runs = [], []
        for k in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            serial = [row for spec in bags for row in run_bag(spec)["rows"]]
            serial_runs.append((time.perf_counter() - t0, time.process_time() - c0))
            t0 = time.perf_counter()
            with open_client(workers=args.workers) as client:
                t_start = time.perf_counter() - t0
                client.run(_warm, kinds)  # every worker: the untimed tasks
                cpu0 = client.run(_cpu)
                t0 = time.perf_counter()
                run = run_campaign(bags, root / f"out{k}", client, progress=False)
                t_cluster = time.perf_counter() - t0
                cpu1 = client.run(_cpu)
            cluster_runs.append((t_cluster, run, [cpu1[w] - cpu0[w] for w in cpu0]))
        load1 = os.getloadavg()
    t_serial, c_serial = min(serial_runs)
    t_cluster, run, per_worker = min(cluster_runs, key=lambda r: r[0])
    errors = [r["error"] for r in serial + run.rows if r["error"]]
    same = _same(serial, run.rows)
    task = sum(run.task_seconds.values())
    task_cpu = sum(run.task_cpu_seconds.values())
    bound = c_serial / max(per_worker)
    print(f"bags: {len(bags)} ({', '.join(sorted({n for n, _ in sources}))}), rows {len(run.rows)}, "
          f"errors {len(errors)}, tables identical: {same}")
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f} ({os.cpu_count()} CPUs)")
    print("| run | wall s | note |")
    print("|---|---|---|")
    print(f"| serial (this process) | {t_serial:.2f} | CPU {c_serial:.2f} s |")
    print(f"| {args.workers} workers | {t_cluster:.2f} | tasks' own wall time {task:.2f} s, CPU {task_cpu:.2f} s; "
          f"cluster start-up {t_start:.2f} s (not included) |")
    print(f"speed-up: {t_serial / t_cluster:.2f}x on {args.workers} workers, best of {repeats} each "
          f"(target >= 1.7x on 2 free cores)")
    print(f"every run, wall s: serial {', '.join(f'{w:.2f}' for w, _ in serial_runs)}; "
          f"{args.workers} workers {', '.join(f'{r[0]:.2f}' for r in cluster_runs)}")
    mid_serial = statistics.median(w for w, _ in serial_runs)
    mid_cluster = statistics.median(r[0] for r in cluster_runs)
    print(f"medians: serial {mid_serial:.2f} s, {args.workers} workers {mid_cluster:.2f} s: "
          f"{mid_serial / mid_cluster:.2f}x")
    print(f"CPU of each worker process over the campaign: {', '.join(f'{c:.2f}' for c in per_worker)} s; "
          f"serial CPU / busiest worker's CPU = {bound:.2f}x (the speed-up with a free core per worker)")
    return 0 if same and not errors else 1


if __name__ == "__main__":
    raise SystemExit(main())
