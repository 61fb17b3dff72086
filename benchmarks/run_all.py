"""Run every ``benchmarks/bench_*.py`` script in turn and print its figures.

Usage: ``python benchmarks/run_all.py [--smoke] [name-substring ...]``. Each script prints its
own table; this runner adds the machine description once at the top. ``--smoke`` passes
``--smoke`` to every script (seconds each, small inputs: what CI runs so that a broken benchmark
fails); the exit status is 1 if any script failed, and the failing scripts are named.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    system = f"{platform.system()} {platform.release()}"
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {system}"


def main() -> int:
    here = Path(__file__).resolve().parent
    args = sys.argv[1:]
    smoke = "--smoke" in args
    wanted = [a for a in args if a != "--smoke"]
    scripts = sorted(p for p in here.glob("bench_*.py") if not wanted or any(w in p.name for w in wanted))
    print(f"machine: {machine()}")
    failed = []
    for script in scripts:
        print(f"\n=== {script.name}{' --smoke' if smoke else ''} ===", flush=True)
        rc = subprocess.call([sys.executable, str(script), *(["--smoke"] if smoke else [])])
        if rc != 0:
            failed.append(f"{script.name} (exit status {rc})")
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
