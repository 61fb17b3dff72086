"""Warm the filter's compiled code before the node subscribes to anything.

The compiled UKF step is loaded from numba's on-disk cache on its first call (0.3-0.7 s on a
loaded 2-core machine; 30-90 s when the cache is cold, see ``parachute-ros warmup``). Met on the
first live sample, that stall backs the input queues up: the first second of estimates comes late
(about 1 % of a minute's samples: the whole p99 of benchmarks/bench_live.py) and IMU samples
waiting more than ``node.max_backlog_s`` are shed. :func:`warm_up` instead runs a throwaway
estimator of the node's system and configuration on 0.2 s of synthetic samples of a store hanging
still at 1000 m (specific force +g along the sensor's z: the values only need to initialise the
filter and run its steps; gating may refuse some); the node calls it from a one-shot timer as
soon as it spins (its start-up log line comes first, its inputs queue meanwhile).
"""

from __future__ import annotations

import time

from parachute_ros.core import atmosphere
from parachute_ros.core.estimator import DescentEstimator, EstimatorConfig
from parachute_ros.core.measurements import BaroSample, ImuSample
from parachute_ros.core.system import System

G = 9.80665  # m/s^2, standard gravity (specific force of a sensor at rest)
IMU_HZ, BARO_HZ, DURATION_S = 400.0, 50.0, 0.2


def _diag(v: float) -> tuple[float, ...]:
    return (v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v)


def warm_up(system: System, cfg: EstimatorConfig) -> tuple[float, int]:
    """Run a throwaway estimator on synthetic samples; returns (wall time it took, s; estimates
    it produced)."""
    t0 = time.perf_counter()
    est = DescentEstimator(system, cfg)
    p = float(atmosphere.pressure_clamped(1000.0))
    n_imu = int(DURATION_S * IMU_HZ)
    every = int(IMU_HZ / BARO_HZ)
    made = 0
    for i in range(n_imu):
        t = 100.0 + i / IMU_HZ
        if i % every == 0:
            made += est.process_baro(BaroSample(t=t, pressure_pa=p, variance_pa2=1.0)) is not None
        made += est.process_imu(ImuSample(t=t + 1e-4, accel=(0.0, 0.0, G), gyro=(0.0, 0.0, 0.0),
                                          accel_cov=_diag(1e-3), gyro_cov=_diag(1e-6))) is not None
    return time.perf_counter() - t0, made
