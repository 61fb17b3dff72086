"""Compiled 3-D quaternion UKF step: median time per IMU sample (target <= 100 us, issue 17).

Times :func:`parachute_ros.core.estimation3d.ukf.imu_step` (predict over one IMU interval + fuse
accelerometer and gyro) on the states of a synthetic spinning drop, one call per sample, after
a warm-up; prints the median wall time, its 90th and 99th percentiles, the median thread CPU
time (less sensitive to a loaded machine), and the offline real-time factor
of the whole run (IMU + barometer, the compiled loop of the offline run). Each call is made from
Python, so the step's figure includes numba's argument unboxing (a few us); the loop's figure
does not.

End to end (target >= 30x real time, issue 17): ``parachute-ros estimate3d`` in a fresh process
on a make-bag spinning, coning drop (360 deg/s, 15 deg, consumer IMU), default 300 s at 400 Hz:
the command's wall time (imports, numba cache loading, bag reading, filter, AHRS baseline,
metrics against the truth, CSV and summary), its real-time factor, and the filter's own wall
time from ``summary.json``, with the default options (``integrator: auto``: Heun at 400 Hz). A
short bag is estimated first (it loads or compiles the kernels).

    PYTHONPATH=$PWD python benchmarks/bench_ukf3d.py            # 400, 100 Hz, 10 s drop, auto/RK4/Heun; 300 s bag
    PYTHONPATH=$PWD python benchmarks/bench_ukf3d.py --smoke    # 100 Hz, 2 s, auto only; 8 s bag
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation3d import ukf
from parachute_ros.core.estimation3d.config import Config3D
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.model import FilterModel
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.jit import jit
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

Array = NDArray[np.float64]


@jit
def _steps(m: FilterModel, ut: ukf.Unscented, xs: Array, ps: Array, Q: Array, dt: float, zs: Array,
           R: Array) -> None:
    """imu_step from each state xs[k - 1], ps[k - 1] with the reading zs[k], in one compiled loop."""
    x, P = np.empty(xs.shape[1]), np.empty((ps.shape[1], ps.shape[2]))
    for k in range(1, xs.shape[0]):
        x[:] = xs[k - 1]
        P[:, :] = ps[k - 1]
        ukf.imu_step(m, ut, x, P, Q, dt, ukf.Measurement(zs[k], R, 0.0))


def bench(rate: float, duration: float, integrator: str) -> None:
    system = load_system("default")
    d = drop3d(system, load_sensor_profile("consumer"),
               DropSpec(spin_dps=360.0, coning_deg=15.0, duration_s=duration), rate_hz=rate, seed=1)
    cfg = Config3D(integrator=integrator)
    n_warm = min(50, d.imu.stamps_s.size)  # loads the compiled loop (numba cache) before timing
    run_compiled(Estimator3D(system, cfg), d.imu.stamps_s[:n_warm], d.imu.accel[:n_warm], d.imu.gyro[:n_warm],
                 d.imu.accel_variance, d.imu.gyro_variance, d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    est = Estimator3D(system, cfg)
    t0 = time.perf_counter()
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                   d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    wall = time.perf_counter() - t0
    dt = 1.0 / rate
    Q = cfg.process_noise(dt)
    R = np.diag([d.imu.accel_variance + cfg.accel_model_std**2] * 3 + [d.imu.gyro_variance] * 3)
    times, cpu = [], []
    for k in range(1, r.t.size):
        x, P = r.x[k - 1].copy(), r.P[k - 1].copy()
        meas = ukf.Measurement(np.concatenate([d.imu.accel[k], d.imu.gyro[k]]), R, 0.0)
        c1, t1 = time.thread_time_ns(), time.perf_counter_ns()
        ukf.imu_step(est.model, est.ut, x, P, Q, dt, meas)
        times.append(time.perf_counter_ns() - t1)
        cpu.append(time.thread_time_ns() - c1)
    zs = np.ascontiguousarray(np.column_stack([d.imu.accel, d.imu.gyro])[-r.t.size:])
    xs, ps = np.ascontiguousarray(r.x), np.ascontiguousarray(r.P)
    _steps(est.model, est.ut, xs[:3], ps[:3], Q, dt, zs[:3], R)  # loads (or compiles) the loop
    c0 = time.thread_time()
    _steps(est.model, est.ut, xs, ps, Q, dt, zs, R)
    loop_us = 1e6 * (time.thread_time() - c0) / (r.t.size - 1)
    us = np.asarray(times[10:], dtype=float) / 1e3
    cpu_us = np.asarray(cpu[10:], dtype=float) / 1e3
    print(f"{rate:g} Hz, {integrator}: compiled imu_step median {np.median(us):.1f} us, "
          f"p90 {np.percentile(us, 90):.1f}, CPU time median {np.median(cpu_us):.1f} us, "
          f"p99 {np.percentile(us, 99):.1f} us ({us.size} samples); in a compiled loop (no Python call) "
          f"mean CPU time {loop_us:.1f} us; whole run {duration / wall:.1f}x real time "
          f"({1e6 * wall / r.t.size:.1f} us per IMU sample incl. barometer, compiled loop); "
          f"load {os.getloadavg()[0]:.2f}", flush=True)


def end_to_end(duration: float, rate: float) -> None:
    system, profile = load_system("default"), load_sensor_profile("consumer")
    with tempfile.TemporaryDirectory() as tmp:
        def bag(name: str, seconds: float) -> Path:
            opts = DropBagOptions(duration_s=seconds, altitude_m=1000.0 + 8.0 * seconds, imu_rate_hz=rate,
                                  seed=3, spin_rate_dps=360.0, coning_deg=15.0)
            return make_drop_bag(system, profile, Path(tmp) / name, opts).path

        def estimate3d(path: Path, out: str) -> tuple[float, dict[str, Any]]:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "parachute_ros.cli.main", "estimate3d", str(path), "--out",
                            str(Path(tmp) / out)], check=True, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            return wall, json.loads((Path(tmp) / out / "summary.json").read_text())

        estimate3d(bag("short", 6.0), "short_out")  # 6 s: past the 5 s the RMS leave out
        t0 = time.perf_counter()
        long_bag = bag("long", duration)
        made = time.perf_counter() - t0
        wall, summary = estimate3d(long_bag, "long_out")
        samples = summary["samples"]
        assert samples["estimates"] > 0.9 * samples["imu"], samples  # the whole bag estimated
        print(f"estimate3d end to end, {duration:g} s {rate:g} Hz bag ({samples['imu']} IMU, {samples['baro']} "
              f"pressures; made in {made:.0f} s): {wall:.1f} s wall, {duration / wall:.1f}x real time; "
              f"filter {summary['wall_s']:.1f} s ({summary['real_time_factor']:.1f}x real time, "
              f"{1e6 * float(summary['wall_s']) / samples['imu']:.1f} us per IMU sample); peak RSS "
              f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MiB; load "
              f"{os.getloadavg()[0]:.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--duration", type=float, default=10.0, help="s of simulated drop (default 10)")
    ap.add_argument("--rates", default="400,100", help="IMU rates, Hz")
    ap.add_argument("--integrators", default="auto,rk4,heun", help="auto: Heun at 400 Hz, RK4 at 100 Hz")
    ap.add_argument("--bag-duration", type=float, default=300.0, help="s of the end-to-end bag (default 300; 0: skip)")
    ap.add_argument("--bag-rate", type=float, default=400.0, help="IMU rate of the end-to-end bag, Hz (default 400)")
    a = ap.parse_args()
    if a.smoke:
        bench(100.0, 2.0, "auto")
        end_to_end(8.0, 100.0)
        return
    for integrator in a.integrators.split(","):
        for rate in a.rates.split(","):
            bench(float(rate), a.duration, integrator)
    if a.bag_duration > 0:
        end_to_end(a.bag_duration, a.bag_rate)


if __name__ == "__main__":
    main()
