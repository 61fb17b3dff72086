"""Synthetic spinning, coning 3-D drops with sensor errors (for the filter's tests and acceptance).

The truth is :func:`..simulate3d.simulate3d` on the IMU grid; the IMU sees the specific force of
its point r (in B from O): f = a_O + omega' x r + omega x (omega x r) - g_B with
a_O = v' + omega x v (v the ground velocity in B), rotated into its axes, then the error model
of :func:`..sensors.simulate_imu`; the barometer sees the standard-atmosphere pressure at the
IMU's altitude through :func:`..sensors.simulate_baro`.

Truth columns (:class:`Drop3D.truth`): t, quaternion q0..q3 of B in E (scalar first), p, q, r,
u_r, v_r, w_r (air-relative velocity of O in B), altitude, wind_up, tilt, alpha_t, descent_rate,
horizontal_air_speed, spin_rate, and the IMU biases (sensor axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.state import quat_enu_to_model
from parachute_ros.core.estimation3d.state import rotations as _rot
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import imu_point_body, sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.model.wind import WindOptions
from parachute_ros.core.sensors.models import (
    BaroMeasurements,
    ImuMeasurements,
    SensorProfile,
    simulate_baro,
    simulate_imu,
)
from parachute_ros.core.simulation.simulate import SimulationOptions
from parachute_ros.core.simulation.simulate3d import Options3D, simulate3d

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Drop3D:
    imu: ImuMeasurements
    baro: BaroMeasurements
    truth: dict[str, Array]


@dataclass(frozen=True)
class DropSpec:
    """The drop: spin about the store's axis at release, deg/s; coning (axis from the air-relative
    velocity out of the tilt plane), deg; steady wind (from the west) and turbulence rms per axis,
    m/s; simulated time, s; release altitude, m MSL; tilt at release, deg."""

    spin_dps: float
    coning_deg: float
    wind_mps: float = 0.0
    turbulence_mps: float = 0.0
    duration_s: float = 20.0
    altitude_m: float = 1000.0
    initial_pitch_deg: float = 10.0


def drop3d(system: System, profile: SensorProfile, drop: DropSpec, *, rate_hz: float, seed: int = 0) -> Drop3D:
    """One drop: truth on the IMU grid (1 / rate_hz), IMU and barometer samples; ``seed`` of the
    turbulence and the sensor errors."""
    opts = SimulationOptions(duration_s=drop.duration_s, altitude_m=drop.altitude_m,
                             initial_pitch_deg=drop.initial_pitch_deg, output_dt_s=1.0 / rate_hz,
                             ground_altitude_m=None)
    wind = WindOptions(speed_mps=drop.wind_mps, direction_deg=270.0, turbulence_mps=drop.turbulence_mps, seed=seed)
    sim = simulate3d(system, opts, Options3D(spin_rate_dps=drop.spin_dps, coning_deg=drop.coning_deg, wind=wind))
    c = sim.columns
    t = np.asarray(c["t"], dtype=float)
    q = quat_enu_to_model(np.column_stack([c["orientation_x"], c["orientation_y"], c["orientation_z"],
                                           c["orientation_w"]]))
    cm = _rot(q)
    w = np.column_stack([c["p"], c["q"], c["r"]])
    v = np.column_stack([c["u"], c["v"], c["w"]])
    wd = np.column_stack([c["p_dot"], c["q_dot"], c["r_dot"]])
    vd = np.column_stack([c["u_dot"], c["v_dot"], c["w_dot"]])
    r = imu_point_body(system)
    g_b = system.gravity_mps2 * cm[:, 2, :]  # C^T (0, 0, g)
    f = vd + np.cross(w, v) + np.cross(wd, r) + np.cross(w, np.cross(w, r)) - g_b
    rs = sensor_from_body(system)
    imu = simulate_imu(t, f @ rs.T, w @ rs.T, profile.imu, rate_hz=rate_hz, seed=seed)
    h_imu = c["altitude"] - cm[:, 2, :] @ r
    t_baro = np.arange(0.0, t[-1] + 1e-9, 1.0 / profile.baro.rate_hz)
    baro = simulate_baro(t, atmosphere.pressure(h_imu), t_baro, profile.baro, seed=seed)
    wind_e = np.column_stack([c["wind_east"], -c["wind_north"], -c["wind_up"]])
    v_r = v - np.einsum("nji,nj->ni", cm, wind_e)
    east_air = c["east_velocity"] - c["wind_east"]
    north_air = c["north_velocity"] - c["wind_north"]
    truth: dict[str, Array] = {
        "t": t, "q0": q[:, 0], "q1": q[:, 1], "q2": q[:, 2], "q3": q[:, 3],
        "p": w[:, 0], "q": w[:, 1], "r": w[:, 2], "u_r": v_r[:, 0], "v_r": v_r[:, 1], "w_r": v_r[:, 2],
        "altitude": np.asarray(c["altitude"], dtype=float), "wind_up": np.asarray(c["wind_up"], dtype=float),
        "tilt": np.asarray(c["theta"], dtype=float), "alpha_t": np.asarray(c["alpha"], dtype=float),
        "descent_rate": np.asarray(c["descent_rate"], dtype=float),
        "horizontal_air_speed": np.hypot(east_air, north_air), "spin_rate": np.asarray(c["spin_rate"], dtype=float),
    }
    for j, ax in enumerate("xyz"):
        truth[f"gyro_bias_{ax}"] = imu.gyro_bias[:, j]
        truth[f"accel_bias_{ax}"] = imu.accel_bias[:, j]
    return Drop3D(imu, baro, truth)
