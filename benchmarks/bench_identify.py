"""Benchmark: ``identify`` of a 60 s drop at 400 + 50 Hz (issue 19 target <= 60 s wall).

    PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_identify.py [--duration 60] [--smoke] [--workers N]

Simulates a cruciform 4:1 drop (tau 0.2 s, k33 2.3, consumer sensors) into a bag, reads it back
and times :func:`parachute_ros.core.identification.run.identify` (learned start values, tau
profile, fit, Fisher information, the tau and k33 slices, the re-simulated pitch) with the
nominal preset as the start system, then the margins with their uncertainty (100 draws)
separately. Prints wall times, filter runs, the load average and the estimates. ``--workers``:
the threads of identify (default: the cores available, at most 4). ``--smoke``: a 10 s drop, no
margin draws.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="drop length, s (default 60)")
    ap.add_argument("--decimate", type=int, default=16, help="IMU samples per filter step (default 16)")
    ap.add_argument("--workers", type=int, help="identify's threads (default: the cores available, at most 4)")
    ap.add_argument("--smoke", action="store_true", help="10 s drop, no margin draws")
    args = ap.parse_args()

    from parachute_ros.bag.reader import read_series
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.estimation import load_estimator_config
    from parachute_ros.core.identification.margins import margins_with_uncertainty
    from parachute_ros.core.identification.parameters import system_with
    from parachute_ros.core.identification.pool import check_workers
    from parachute_ros.core.identification.run import identify
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.sensors.models import load_sensor_profile

    duration = 10.0 if args.smoke else args.duration
    nominal = load_system("cruciform_4to1")
    truth = system_with(nominal, {"k33": 2.3, "tau": 0.2})
    with tempfile.TemporaryDirectory() as tmp:
        bag = make_drop_bag(truth, load_sensor_profile("consumer"), Path(tmp) / "drop.mcap",
                            DropBagOptions(duration_s=duration, seed=1)).path
        t0 = time.perf_counter()
        series = read_series(bag, missing="skip")
        t_read = time.perf_counter() - t0
        cfg = load_estimator_config(None)
        load0 = os.getloadavg()
        t0, c0 = time.perf_counter(), time.process_time()
        ident = identify([series], nominal, cfg, decimation=args.decimate, workers=args.workers)
        t_id, c_id = time.perf_counter() - t0, time.process_time() - c0
        t0 = time.perf_counter()
        samples = 0 if args.smoke else 100
        margins_with_uncertainty(nominal, ident.values, ident.fit.fisher.covariance, ident.names,
                                 altitude_m=ident.extra["mean_altitude_m"], samples=samples)
        t_m = time.perf_counter() - t0
    print(f"bag: {duration:g} s, {len(series)} samples (400 Hz IMU + 50 Hz baro), read {t_read:.2f} s")
    print(f"identify: {t_id:.1f} s wall ({c_id:.1f} s CPU of this process's threads: the machine is shared), "
          f"{ident.fit.evaluations} filter runs "
          f"({t_id / ident.fit.evaluations:.2f} s each), decimation {args.decimate}, "
          f"workers {check_workers(args.workers)}")
    print(f"margins with {samples} draws: {t_m:.1f} s")
    print(f"total identify + margins: {t_id + t_m:.1f} s (target <= 60 s for 60 s)")
    print("load average (1, 5, 15 min) before identify: " + ", ".join(f"{x:.2f}" for x in load0)
          + "; at the end: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    for n in ident.names:
        print(f"  {n:9s} {ident.fit.values[n]:.5g} +- {ident.fit.fisher.std[n]:.2g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
