"""``parachute-ros warmup``: compile and cache the numba kernels once.

The simulator engines (planar and 3-D), the compiled UKF steps (live, planar and 3-D) and the
compiled runs of samples (offline, planar and 3-D) are compiled by numba on their first call and
cached on disk (30-90 s each on this kind of machine). A node that met that first call on its
first sample would stall and shed samples meanwhile, so ``make`` runs this right after installing.
Without numba it only checks that the NumPy paths run.
"""

from __future__ import annotations

import argparse
import time

from parachute_ros.core import jit
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.core.paths import config_dir
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bag", default=None,
                        help="bag whose first samples feed the filter (default: bags/hemispherical_drop)")


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    system = load_system("default")
    sim = simulate(system, SimulationOptions(duration_s=2.0, altitude_m=1000.0))
    t1 = time.perf_counter()
    print(f"simulator ({sim.engine} engine) ready in {t1 - t0:.1f} s", flush=True)
    from parachute_ros.core.simulation.simulate3d import Options3D, simulate3d

    simulate3d(system, SimulationOptions(duration_s=1.0, altitude_m=1000.0, time_lag_s=0.1),
               Options3D(spin_rate_dps=90.0, coning_deg=5.0))
    t1b = time.perf_counter()
    print(f"3-D simulator ready in {t1b - t1:.1f} s", flush=True)
    t1 = t1b
    from parachute_ros.bag.reader import read_samples

    bag = args.bag or str(config_dir().parent / "bags" / "hemispherical_drop")
    samples = read_samples(bag)
    est = DescentEstimator(system, EstimatorConfig.defaults())
    n = 0
    for s in samples[:800]:
        if isinstance(s, ImuSample):
            est.process_imu(s)
        elif isinstance(s, BaroSample):
            est.process_baro(s)
        n += 1
    t2 = time.perf_counter()
    print(f"live estimator ready in {t2 - t1:.1f} s ({n} samples of {bag})", flush=True)
    from parachute_ros.core.estimation3d.live import LiveEstimator3D

    # the 3-D steps need only their first calls (one barometer and a few IMU steps after the
    # initialisation); uncompiled (no numba) each IMU step takes tens of ms
    n3 = 200 if jit.AVAILABLE else 20
    est3 = LiveEstimator3D(system, EstimatorConfig.defaults())
    for s in samples[:n3]:
        if isinstance(s, ImuSample):
            est3.process_imu(s)
        elif isinstance(s, BaroSample):
            est3.process_baro(s)
    t2b = time.perf_counter()
    print(f"live 3-D estimator ready in {t2b - t2:.1f} s", flush=True)
    t2 = t2b
    from parachute_ros.bag.reader import read_series
    from parachute_ros.core.evaluation.offline import run_offline

    series = read_series(bag)
    run_offline(series.part(0, 800), system, EstimatorConfig.defaults())
    t3 = time.perf_counter()
    print(f"offline estimator ready in {t3 - t2:.1f} s", flush=True)
    from parachute_ros.core.estimation3d.estimator import Estimator3D
    from parachute_ros.core.estimation3d.run import run_compiled

    t_end = float(series.t[n3])  # the same first samples (a part keeps whole columns: cut them by time)
    imu, baro = series.imu, series.baro
    ki, kb = imu.t <= t_end, baro.t <= t_end
    run_compiled(Estimator3D(system), imu.t[ki], imu.accel[ki], imu.gyro[ki], 0.05**2, 0.005**2, baro.t[kb],
                 baro.pressure_pa[kb], 9.0)
    print(f"offline 3-D estimator ready in {time.perf_counter() - t3:.1f} s")
    return 0
