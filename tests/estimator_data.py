"""Seeded synthetic drop data for the estimator tests (in memory, no bag needed).

Truth: :func:`core.simulation.simulate.simulate` of a preset with the *variable* apparent-mass table
(illustrative_hemispherical); the filter runs with the preset's constant coefficients, so its
model is not perfect. Sensors: the error model of :mod:`parachute_ros.core.sensors.models` with a
profile from ``config/sensors`` (default ``consumer``: ICM-42688-P + MS5611, i.e. turn-on
biases, scale factors, bias random walk, white noise, quantisation, stamp jitter, baro lag and
offset), the same model the synthetic bags use. Specific force and rate at the IMU point with the
system's lever arm and mounting rotation (core.kinematics); the barometer reads the
standard-atmosphere pressure at the IMU point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.evaluation.draws import accel_bias_x_path, draw_states
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import (
    gyro_body,
    imu_point_body,
    sensor_from_body,
    specific_force_body,
    to_sensor,
)
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.sensors.models import load_sensor_profile, simulate_baro, simulate_imu
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

Array = NDArray[np.float64]
VARIABLE_AM = {"apparent_mass": {"model": "table", "table": "illustrative_hemispherical"}}


@dataclass
class Drop:
    samples: list[ImuSample | BaroSample]  # merged in stamp order
    truth: dict[str, Array]  # simulate() columns + lateral_velocity, at the IMU grid times
    truth_system: System
    filter_system: System
    accel_bias_body: Array  # (x, y, z) body axes, turn-on value
    gyro_bias_body: Array
    baro_offset_pa: float
    gyro_scale_pitch: float = 0.0  # drawn scale-factor error of the body-y (pitch) rate reading
    accel_bias_x_path: Array | None = None  # (N,) body-x accelerometer bias at the truth times


def make_drop(preset: str, *, duration_s: float = 30.0, imu_rate_hz: float = 100.0,
              baro_rate_hz: float = 50.0, seed: int = 1, initial_pitch_deg: float = 10.0,
              altitude_m: float = 1000.0, sensors: str = "consumer", imu: bool = True,
              baro: bool = True, overrides: dict[str, object] | None = None) -> Drop:
    truth_sys = load_system(preset, overrides={**VARIABLE_AM, **(overrides or {})})
    filt_sys = load_system(preset, overrides=overrides or {})
    profile = load_sensor_profile(sensors)
    sim = simulate(truth_sys, SimulationOptions(
        duration_s=duration_s, altitude_m=altitude_m, initial_pitch_deg=initial_pitch_deg,
        output_dt_s=1.0 / imu_rate_hz, ground_altitude_m=None))
    c = sim.columns
    t = c["t"]
    r_sb = sensor_from_body(truth_sys)
    point = imu_point_body(truth_sys)
    f_b = specific_force_body(c["theta"], c["u"], c["w"], c["q"], c["u_dot"], c["w_dot"],
                              c["q_dot"], point, truth_sys.gravity_mps2)
    accel = np.ascontiguousarray(to_sensor(r_sb, f_b).T)
    gyro = np.ascontiguousarray(to_sensor(r_sb, gyro_body(c["q"])).T)
    im = simulate_imu(t, accel, gyro, profile.imu, rate_hz=imu_rate_hz, seed=seed)
    samples: list[ImuSample | BaroSample] = []
    if imu:
        acov = tuple((np.eye(3) * im.accel_variance).ravel().tolist())
        gcov = tuple((np.eye(3) * im.gyro_variance).ravel().tolist())
        for k in range(t.size):
            samples.append(ImuSample(
                t=float(im.stamps_s[k]), accel=(float(im.accel[k, 0]), float(im.accel[k, 1]),
                                                float(im.accel[k, 2])),
                gyro=(float(im.gyro[k, 0]), float(im.gyro[k, 1]), float(im.gyro[k, 2])),
                accel_cov=acov, gyro_cov=gcov))
    h_imu = c["altitude"] + point[0] * np.sin(c["theta"]) - point[2] * np.cos(c["theta"])
    tb = np.arange(0.0, float(t[-1]) + 1e-12, 1.0 / baro_rate_hz)
    bm = simulate_baro(t, atmosphere.pressure_clamped(h_imu), tb, profile.baro, seed=seed)
    if baro:
        samples += [BaroSample(t=float(a), pressure_pa=float(p), variance_pa2=bm.variance_pa2)
                    for a, p in zip(bm.stamps_s, bm.pressure_pa, strict=True)]
    samples.sort(key=lambda s: (s.t, isinstance(s, BaroSample)))
    truth = dict(c)
    truth["lateral_velocity"] = c["u"] * np.cos(c["theta"]) + c["w"] * np.sin(c["theta"])
    r_bs = r_sb.T
    drawn = draw_states({"accel_bias_t0_mps2": im.accel_bias[0], "gyro_scale_factor": im.gyro_scale,
                         "baro_offset_pa": bm.offset_pa}, truth_sys)  # body y reads (1 + scale) q
    bias_path = accel_bias_x_path({f"imu_accel_bias_{a}": im.accel_bias[:, j] for j, a in enumerate("xyz")},
                                  truth_sys)
    return Drop(samples, truth, truth_sys, filt_sys, r_bs @ im.accel_bias[0],
                r_bs @ im.gyro_bias[0], bm.offset_pa, drawn["gyro_scale"], bias_path)


@lru_cache(maxsize=8)
def cached_drop(preset: str, duration_s: float = 30.0, seed: int = 1) -> Drop:
    return make_drop(preset, duration_s=duration_s, seed=seed)


def full_states(samples: Sequence[ImuSample | BaroSample], system: System, cfg: EstimatorConfig
                ) -> tuple[Array, Array, Array, list[str]]:
    """Stamps, full states and covariances (every state) after each sample that gave an
    estimate, through the per-sample API, and the layout's state names."""
    est = DescentEstimator(system, cfg)
    ts, xs, ps = [], [], []
    for s in samples:
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if e is not None:
            ts.append(e.t)
            xs.append(est.x)
            ps.append(est.P)
    return np.array(ts), np.array(xs), np.array(ps), list(est.layout.names)
