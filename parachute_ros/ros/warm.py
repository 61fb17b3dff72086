"""Warm the filter's compiled code before the node subscribes to anything.

The compiled UKF step is loaded from numba's on-disk cache on its first call (0.3-0.7 s on a
loaded 2-core machine; 30-90 s when the cache is cold, see ``parachute-ros warmup``). Met on the
first live sample, that stall backs the input queues up: the first second of estimates comes late
(about 1 % of a minute's samples: the whole p99 of benchmarks/bench_live.py) and IMU samples
waiting more than ``node.max_backlog_s`` are shed. :func:`warm_up` instead runs a throwaway
estimator of the node's system and configuration on 0.2 s of synthetic samples of a store hanging
still at 1000 m (specific force +g along the sensor's z: the values only need to initialise the
filter and run its steps; gating may refuse some). The node runs it in a background thread as it
starts and subscribes to its inputs only once it returned (``~/ready``, msg_docs/topics.md);
:func:`needs_compile` tells beforehand whether the cache is cold, :func:`compiled_now` afterwards
whether the warm-up compiled.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from parachute_ros.core import jit, jit_cache
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation3d.live import LiveEstimator3D
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

G = 9.80665  # m/s^2, standard gravity (specific force of a sensor at rest)
IMU_HZ, BARO_HZ, DURATION_S = 400.0, 50.0, 0.2


@dataclass
class WarmState:
    """Progress of the node's warm-up (set by its thread, read by the executor's)."""

    compile_expected: bool  # the cache was cold when the node started (needs_compile)
    started: float = field(default_factory=time.monotonic)  # wall s (monotonic)
    seconds: float | None = None  # how long it took, once done
    compiled: bool = False  # it compiled (a cache miss) rather than loaded
    error: str | None = None
    done: threading.Event = field(default_factory=threading.Event)

    def finish(self, *, seconds: float | None = None, compiled: bool = False, error: str | None = None) -> None:
        self.seconds = time.monotonic() - self.started if seconds is None else seconds
        self.compiled, self.error = compiled, error
        self.done.set()


def _diag(v: float) -> tuple[float, ...]:
    return (v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v)


def warm_up(system: System, cfg: EstimatorConfig, *, model: str = "pitch_plane") -> tuple[float, int]:
    """Run a throwaway estimator of ``model`` (``node.model``) on synthetic samples; returns (wall
    time it took, s; estimates it produced)."""
    t0 = time.perf_counter()
    est = LiveEstimator3D(system, cfg) if model == "spatial" else DescentEstimator(system, cfg)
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


#: the compiled entry points of the live filter steps (module.qualname in numba's cache)
LIVE_STEP = "steps.one_sample"
LIVE_STEPS_3D = ("ukf.imu_step", "spatial_estimate.moments")


def needs_compile(model: str = "pitch_plane") -> bool:
    """True when numba is used and its cache holds no entry of the live filter step of ``model``
    for the current sources: the warm-up then compiles (30-90 s) instead of loading (< 1 s)."""
    if not jit.AVAILABLE:
        return False
    if model == "spatial":
        from parachute_ros.core.estimation3d import _cache

        return not jit_cache.is_cached(_cache.CACHE_GROUP, list(LIVE_STEPS_3D))
    from parachute_ros.core.estimation import kernel

    return not jit_cache.is_cached(kernel.CACHE_GROUP, [LIVE_STEP])


def compiled_now(model: str = "pitch_plane") -> bool:
    """True when this process compiled the live filter step of ``model`` (a cache miss) rather
    than loading it."""
    if model == "spatial":
        from parachute_ros.core.estimation3d import ukf

        return jit.compile_stats(ukf.imu_step)[1] > 0
    from parachute_ros.core.estimation import steps

    return jit.compile_stats(steps.one_sample)[1] > 0
