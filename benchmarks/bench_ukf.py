"""Benchmark: UKF predict + IMU update per sample, the compiled filter vs the filterpy reference.

    .venv/bin/python benchmarks/bench_ukf.py             # everything below
    .venv/bin/python benchmarks/bench_ukf.py --quick     # fewer repetitions
    .venv/bin/python benchmarks/bench_ukf.py --smoke     # a few repetitions, no compile runs (CI)

Same model and inputs for every backend: a default-configuration filter (hemispherical preset)
warmed up on 1 s of a seeded synthetic 400 Hz drop; its state (x, P), the next IMU sample's
measurements are then fed to each backend's ``step`` again and again (prediction over 1/400 s,
accelerometer and gyro updates with the gate and the P conditioning, as the estimator uses it;
x and P restored before each repetition). Printed: median and p90 per sample for each backend,
the ratio reference/compiled (target >= 40) and the compiled median (target <= 50 us);
then the scaling against the state dimension (bias, parameter and lag states switched on one
after the other) and against the IMU rate, the end-to-end ``DescentEstimator.process_imu``
cost, a cProfile summary of process_imu, and the first-call (numba compile or cache load) time
with a cold and a warm cache (subprocesses).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from estimator_data import make_drop  # noqa: E402

from parachute_ros.core.estimation.config import EstimatorConfig  # noqa: E402
from parachute_ros.core.estimation.estimator import DescentEstimator  # noqa: E402
from parachute_ros.core.estimation.sensors import imu_measurements  # noqa: E402
from parachute_ros.core.model.system import load_system  # noqa: E402
from parachute_ros.core.sensors.samples import ImuSample  # noqa: E402

BACKENDS = ("compiled", "reference")
SMOKE = {"on": False}  # --smoke: a few repetitions of the slow backends
LAYOUTS = [  # (label, estimator options); each adds states to the previous one
    ("kinematic + IMU/baro biases", {"model.disturbance_states": False,
                                     "model.estimate_apparent_mass": False,
                                     "model.estimate_drag_scale": False, "model.vertical_wind": False}),
    ("+ drag scale", {"model.disturbance_states": False, "model.estimate_apparent_mass": False,
                      "model.vertical_wind": False}),
    ("+ disturbance accelerations", {"model.estimate_apparent_mass": False, "model.vertical_wind": False}),
    ("+ apparent-mass parameters", {"model.vertical_wind": False}),
    ("+ vertical wind (default)", {}),
    ("+ Pade lag states", {"model.time_lag": "pade"}),
    ("+ second-order Pade lag rates", {"model.time_lag": "pade", "model.pade_order": 2}),
]


def _system(options: dict[str, Any]) -> Any:
    if options.get("model.time_lag") == "pade":
        return load_system("hemispherical", overrides={"time_lag": {"tau_s": 0.2}})
    return load_system("hemispherical")


class Case:
    """A warm filter state and the inputs of one IMU step, shared by every backend."""

    def __init__(self, options: dict[str, Any], rate_hz: float = 400.0, *,
                 warm_backend: str = "compiled", warm_s: float = 1.0) -> None:
        self.cfg = EstimatorConfig.defaults().with_updates(options)
        drop = make_drop("hemispherical", duration_s=1.2, imu_rate_hz=rate_hz, seed=2)
        self.system = _system(options)
        warm = DescentEstimator(self.system, self.cfg, backend=warm_backend)
        imu = [s for s in drop.samples if isinstance(s, ImuSample)]
        for s in drop.samples:
            if s.t > warm_s:
                break
            warm.process_imu(s) if isinstance(s, ImuSample) else warm.process_baro(s)
        nxt = next(s for s in imu if s.t > warm.t)
        self.dt = 1.0 / rate_hz  # nominal IMU period (the stamps jitter)
        self.x, self.P = warm.x, warm.P
        self.meas = imu_measurements(nxt, warm.frames, self.cfg)
        self.n = warm.layout.n
        self.samples = drop.samples
        self.gate = warm.gate()._replace(consecutive=np.zeros(4, dtype=np.int64))

    def backend(self, name: str) -> Any:
        est = DescentEstimator(self.system, self.cfg, backend=name)
        return est.backend

    def step(self, b: Any) -> None:
        b.x, b.P = self.x.copy(), self.P.copy()
        b.step(self.dt, self.meas, self.gate)

    def time(self, name: str, reps: int) -> list[float]:
        b = self.backend(name)
        for _ in range(3):
            self.step(b)
        out = []
        for _ in range(reps):
            t0 = time.perf_counter()
            self.step(b)
            out.append(time.perf_counter() - t0)
        return out


def _us(v: float) -> str:
    return f"{v * 1e6:9.1f}"


def per_sample(reps: int) -> None:
    case = Case({})
    print(f"\nUKF predict + IMU update per sample (n = {case.n} states, dt = {case.dt * 1e3:.2f} ms,"
          f" {len(case.meas)} updates: {', '.join(m.sensor for m in case.meas)})")
    print(f"{'backend':10s} {'median us':>9s} {'p90 us':>9s} {'reps':>6s}")
    med = {}
    for name in BACKENDS:
        ts = case.time(name, reps if name != "reference" else 3 if SMOKE["on"] else max(50, reps // 20))
        med[name] = statistics.median(ts)
        print(f"{name:10s} {_us(med[name])} {_us(float(np.percentile(ts, 90)))} {len(ts):6d}")
    r = med["reference"] / med["compiled"]
    print(f"ratio reference/compiled = {r:.1f}x (target >= 40x: {'met' if r >= 40 else 'NOT met'});"
          f" compiled median {med['compiled'] * 1e6:.1f} us (target <= 50 us: "
          f"{'met' if med['compiled'] <= 50e-6 else 'NOT met'})")


def scaling_state(reps: int) -> None:
    print("\nscaling with the state dimension (median us per IMU sample, 400 Hz)")
    print(f"{'states':>6s} {'sigma':>5s} {'compiled':>9s} {'reference':>9s}"
          f" {'ref/comp':>8s}  layout")
    for label, options in LAYOUTS:
        case = Case(options)
        med = {name: statistics.median(case.time(name, reps if name != "reference"
                                                 else 3 if SMOKE["on"] else max(30, reps // 30)))
               for name in BACKENDS}
        print(f"{case.n:6d} {2 * case.n + 1:5d} {_us(med['compiled'])}"
              f" {_us(med['reference'])} {med['reference'] / med['compiled']:7.1f}x  {label}")


def scaling_rate(reps: int) -> None:
    print("\nscaling with the IMU rate (default layout; RK4 substeps = ceil(dt / 10 ms))")
    print(f"{'rate Hz':>7s} {'substeps':>8s} {'compiled us':>11s} {'core %':>7s}")
    for rate in (50.0, 100.0, 200.0, 400.0, 1000.0):
        case = Case({}, rate_hz=rate)
        c = statistics.median(case.time("compiled", reps))
        sub = max(1, int(np.ceil(case.dt / 0.01 - 1e-9)))
        print(f"{rate:7.0f} {sub:8d} {c * 1e6:11.1f} {100 * c * rate:6.2f}%")


def end_to_end(duration_s: float, reference_samples: int = 600) -> None:
    print("\nend to end: DescentEstimator.process_imu / process_baro over a 400 Hz + 50 Hz stream"
          " (sample checks, gating, P repair, outputs included)")
    drop = make_drop("hemispherical", duration_s=duration_s, imu_rate_hz=400.0, seed=3)
    for name in BACKENDS:
        samples = drop.samples if name != "reference" else drop.samples[:reference_samples]
        est = DescentEstimator(drop.filter_system, EstimatorConfig.defaults(), backend=name)
        ts: dict[str, list[float]] = {"imu": [], "baro": []}
        for s in samples:
            t0 = time.perf_counter()
            if isinstance(s, ImuSample):
                est.process_imu(s)
                ts["imu"].append(time.perf_counter() - t0)
            else:
                est.process_baro(s)
                ts["baro"].append(time.perf_counter() - t0)
        imu = ts["imu"][len(ts["imu"]) // 10:]
        print(f"  {name:10s} imu median {statistics.median(imu) * 1e6:8.1f} us, p99"
              f" {np.percentile(imu, 99) * 1e6:8.1f} us; baro median"
              f" {statistics.median(ts['baro']) * 1e6:8.1f} us; {len(samples)} samples")
    est = DescentEstimator(drop.filter_system, EstimatorConfig.defaults())
    prof = cProfile.Profile()
    prof.enable()
    for s in drop.samples:
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(14)
    lines = [ln for ln in out.getvalue().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if "ncalls" in ln)
    print("cProfile of the compiled path (tottime order; the numba calls are the kernel):")
    for ln in lines[start - 1:start + 15]:
        print("  " + ln.replace(str(ROOT) + "/", ""))


FIRST_CALL = """
import time, sys
t0 = time.perf_counter()
sys.path.insert(0, {tests!r}); sys.path.insert(0, {root!r})
from bench_ukf import Case
case = Case({{}}, warm_backend="reference", warm_s=0.05)
t1 = time.perf_counter()
b = case.backend("compiled")
case.step(b)
t2 = time.perf_counter()
print(f"{{t1 - t0:.2f}} {{t2 - t1:.3f}}")
"""


def first_call() -> None:
    print("\nfirst call of the compiled backend (construction + first predict/updates):")
    code = FIRST_CALL.format(tests=str(ROOT / "tests"), root=str(ROOT / "benchmarks"))
    with tempfile.TemporaryDirectory() as cache:
        for label, env in (("cold cache (fresh NUMBA_CACHE_DIR: compile everything)",
                            {"NUMBA_CACHE_DIR": cache}),
                           ("warm cache (same NUMBA_CACHE_DIR, second process)",
                            {"NUMBA_CACHE_DIR": cache}),
                           ("warm cache (default cache dir)", {})):
            out = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env},
                                 capture_output=True, text=True, check=True).stdout.split()
            print(f"  {label}: {float(out[1]):6.3f} s (before it: imports + test data with"
                  f" the reference backend {float(out[0]):.2f} s)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--no-first-call", action="store_true", help="skip the compile-time runs")
    ap.add_argument("--smoke", action="store_true", help="a few repetitions, short stream, no"
                    " compile-time runs (CI)")
    args = ap.parse_args()
    reps = 30 if args.smoke else 300 if args.quick else 3000
    if args.smoke:
        SMOKE["on"] = True
    load = os.getloadavg()[0]
    print(f"load average (1 min) at start: {load:.2f} on {os.cpu_count()} cores")
    per_sample(reps)
    scaling_state(reps // 3)
    scaling_rate(reps // 3)
    end_to_end(2.0 if args.smoke else 3.0 if args.quick else 10.0, 60 if args.smoke else 600)
    if not (args.no_first_call or args.smoke):
        first_call()
    print(f"load average (1 min) at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
