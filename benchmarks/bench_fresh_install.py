"""The first run after a fresh install: warm-up times, then coverage and latency of a replay.

Usage: ``python benchmarks/bench_fresh_install.py [--bag-duration S] [--no-replay] [--smoke]``
(``--smoke``: the fresh copy and both warm-ups with numba off, ``PARACHUTE_ROS_NUMBA=0``, no
replay: seconds, so that CI runs the script; ``tests/test_fresh_install.py`` covers the compile).

Copies the package, its config and sample bags into a temporary folder (no ``__pycache__``,
``PYTHONDONTWRITEBYTECODE=1``: a fresh checkout), runs ``parachute-ros warmup`` twice (the first
compiles every numba kernel, the second must load them: issue 20 found it compiling again), then
``parachute-ros up --bag bags/hemispherical_drop --record`` from the copy and prints the coverage
(IMU and barometer samples that yielded an estimate) and the node's latency (receipt to
publication) from its last diagnostics.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _env(root: Path, *, numba: bool = True) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
    if not numba:
        env["PARACHUTE_ROS_NUMBA"] = "0"
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for key in ("NUMBA_CACHE_DIR", "PARACHUTE_ROS_CONFIG"):
        env.pop(key, None)
    return env


def _cli(root: Path, *args: str, numba: bool = True) -> tuple[float, subprocess.CompletedProcess[str]]:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "parachute_ros.cli.main", *args], cwd=root, env=_env(root, numba=numba),
                         capture_output=True, text=True, timeout=1800)
    return time.perf_counter() - t0, res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bag-duration", type=float, default=None, help="play only this many s of the bag")
    ap.add_argument("--no-replay", action="store_true", help="only the two warm-ups")
    ap.add_argument("--smoke", action="store_true", help="numba off, no replay (a check that the script runs)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="parachute_fresh_") as tmp:
        root = Path(tmp)
        shutil.copytree(REPO / "parachute_ros", root / "parachute_ros", ignore=shutil.ignore_patterns("__pycache__"))
        for d in ("config", "bags"):
            shutil.copytree(REPO / d, root / d)
        for n in (1, 2):
            wall, res = _cli(root, "warmup", numba=not args.smoke)
            if res.returncode != 0:
                print(res.stdout, res.stderr)
                return 1
            print(f"warmup {n}: {wall:.1f} s")
        if args.no_replay or args.smoke:
            return 0
        from parachute_ros.ros.coverage import (
            coverage,
            last_values,
            node_counts,
            played_stamps,
            recorded_estimate_stamps,
        )

        rec = root / "rec"
        extra = ["--duration", repr(args.bag_duration)] if args.bag_duration else []
        wall, res = _cli(root, "up", "--bag", "bags/hemispherical_drop", "--record", str(rec), "--quiet", *extra)
        bag = root / "bags" / "hemispherical_drop"
        cov = coverage(played_stamps(bag, ["/imu/data", "/baro"], duration_s=args.bag_duration),
                       recorded_estimate_stamps(rec), node=node_counts(rec))
        print(f"up --bag bags/hemispherical_drop: exit {res.returncode}, {wall:.1f} s")
        print("\n".join(cov.lines()))
        values = last_values(rec)
        for key in ("latency mean (ms)", "latency max (ms)", "warm_up.seconds", "warm_up.compiled"):
            print(f"  {key}: {values.get(key, '-')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
