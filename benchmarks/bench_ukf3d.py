"""Compiled 3-D quaternion UKF step: median time per IMU sample (target <= 100 us, issue 17).

Times :func:`parachute_ros.core.estimation3d.ukf.imu_step` (predict over one IMU interval + fuse
accelerometer and gyro) on the states of a synthetic spinning drop, one call per sample, after
a warm-up; prints the median wall time, its 90th and 99th percentiles, the median thread CPU
time (less sensitive to a loaded machine), and the offline real-time factor
of the whole run (IMU + barometer, the compiled loop of the offline run).

    PYTHONPATH=$PWD python benchmarks/bench_ukf3d.py            # 400 Hz, 10 s drop, RK4 and Heun
    PYTHONPATH=$PWD python benchmarks/bench_ukf3d.py --smoke    # 100 Hz, 2 s, RK4 only
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from parachute_ros.core.estimation3d import ukf
from parachute_ros.core.estimation3d.config import Config3D
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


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
    us = np.asarray(times[10:], dtype=float) / 1e3
    cpu_us = np.asarray(cpu[10:], dtype=float) / 1e3
    print(f"{rate:g} Hz, {integrator}: compiled imu_step median {np.median(us):.1f} us, "
          f"p90 {np.percentile(us, 90):.1f}, CPU time median {np.median(cpu_us):.1f} us, "
          f"p99 {np.percentile(us, 99):.1f} us ({us.size} samples); whole run {duration / wall:.1f}x real time "
          f"({1e6 * wall / r.t.size:.1f} us per IMU sample incl. barometer, compiled loop)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--duration", type=float, default=10.0, help="s of simulated drop (default 10)")
    ap.add_argument("--rates", default="400,100", help="IMU rates, Hz")
    ap.add_argument("--integrators", default="rk4,heun")
    a = ap.parse_args()
    if a.smoke:
        bench(100.0, 2.0, "rk4")
        return
    for integrator in a.integrators.split(","):
        for rate in a.rates.split(","):
            bench(float(rate), a.duration, integrator)


if __name__ == "__main__":
    main()
