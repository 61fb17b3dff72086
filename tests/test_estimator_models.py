"""Process and measurement models of the UKF against the simulator and core.kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.sensors import imu_measurements
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import (
    gyro_body,
    imu_point_body,
    sensor_from_body,
    sensor_orientation_enu,
    specific_force_body,
    to_sensor,
)
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import ImuSample
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

MOUNT = {"imu": {"position_m": [0.05, -0.02, 0.3], "mounting_rpy_deg": [20.0, 180.0, 90.0]}}
CFG = EstimatorConfig.defaults()


@pytest.fixture(scope="module")
def run():  # type: ignore[no-untyped-def]
    system = load_system("hemispherical", overrides=MOUNT)
    sim = simulate(system, SimulationOptions(duration_s=6.0, output_dt_s=0.01,
                                             ground_altitude_m=None))
    return system, sim


def _states(est: DescentEstimator, c: dict[str, np.ndarray]) -> np.ndarray:
    x = np.zeros((c["t"].size, est.layout.n))
    for i, name in enumerate(("altitude", "theta", "u", "w", "q")):
        x[:, i] = c[name]
    return x


def test_accelerometer_and_gyro_models_match_the_sensor_kinematics(run) -> None:  # type: ignore[no-untyped-def]
    """hx at the true state (zero biases) = the true readings rotated into body axes, with a
    lever arm and a non-trivial mounting rotation: specific force, lever-arm terms, frames."""
    system, sim = run
    c = sim.columns
    est = DescentEstimator(system, CFG)
    r_sb, point = sensor_from_body(system), imu_point_body(system)
    f_s = to_sensor(r_sb, specific_force_body(c["theta"], c["u"], c["w"], c["q"], c["u_dot"],
                                              c["w_dot"], c["q_dot"], point, 9.80665)).T
    w_s = to_sensor(r_sb, gyro_body(c["q"])).T
    x = _states(est, c)
    f_model = est.model.measure(x, "accel")
    g_model = est.model.measure(x, "gyro")
    for k in (0, 150, 420):
        meas = imu_measurements(ImuSample(t=float(c["t"][k]), accel=tuple(f_s[k]),
                                          gyro=tuple(w_s[k])), est.frames, CFG)
        accel, gyro = meas[0], meas[1]
        assert np.allclose(accel.z, f_model[k], atol=1e-9)
        assert np.allclose(gyro.z, g_model[k], atol=1e-12)
    assert np.max(np.abs(f_model[:, 0])) > 1.0  # the pendulum motion is really exercised


def test_barometer_model_reads_the_pressure_at_the_imu_point(run) -> None:  # type: ignore[no-untyped-def]
    system, sim = run
    c = sim.columns
    est = DescentEstimator(system, CFG)
    x = _states(est, c)
    p = imu_point_body(system)
    h_imu = c["altitude"] + p[0] * np.sin(c["theta"]) - p[2] * np.cos(c["theta"])
    assert np.allclose(est.model.measure(x, "baro")[:, 0], atmosphere.pressure(h_imu), rtol=1e-12)


def test_prediction_follows_the_simulator_when_the_model_is_exact(run) -> None:  # type: ignore[no-untyped-def]
    """RK4 with 10 ms substeps over 1 s from the true state reproduces DOP853 (same model)."""
    system, sim = run
    c = sim.columns
    est = DescentEstimator(system, CFG.with_updates({"model.estimate_apparent_mass": False}))
    x = _states(est, c)
    for k in (0, 200):
        y = est.model.propagate(x[k], 1.0)
        for i, name in enumerate(("altitude", "theta", "u", "w", "q")):
            assert y[i] == pytest.approx(c[name][k + 100], abs=2e-5), name


def test_fast_and_per_point_process_models_agree() -> None:
    system = load_system("cruciform_4to1")
    est = DescentEstimator(system, CFG)
    rng = np.random.default_rng(3)
    x = np.zeros((9, est.layout.n))
    x[:, 0] = 1000 + rng.normal(0, 50, 9)
    x[:, 1:5] = rng.normal(0, [0.2, 1.0, 1.0, 0.3], (9, 4)) + np.array([0.0, 0.0, 7.5, 0.0])
    x[:, 5:] = rng.normal(0, 0.05, (9, est.layout.n - 5))
    batch = est.model.propagate(x, 0.023)
    single = np.array([est.model.propagate(xi, 0.023) for xi in x])
    assert np.max(np.abs(batch - single)) < 1e-12


def _derivative(est: DescentEstimator, x: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """Time derivative of the filter's model at x: central difference of its propagation."""
    out: np.ndarray = (est.model.propagate(x, h) - est.model.propagate(x, -h)) / (2.0 * h)
    return out


def test_drag_scale_changes_the_terminal_speed_as_one_over_root_s() -> None:
    system = load_system("cruciform_4to1")
    est = DescentEstimator(system, CFG.with_updates({"model.disturbance_states": False,
                                                     "model.estimate_apparent_mass": False}))
    v0 = system.derived(altitude_m=1000.0).V0
    x = np.zeros(est.layout.n)
    x[0], x[3] = 1000.0, v0
    i = est.layout.index("log_drag_scale")
    assert _derivative(est, x)[3] == pytest.approx(0.0, abs=1e-9)
    x[i] = math.log(1.44)
    x[3] = v0 / 1.2
    assert _derivative(est, x)[3] == pytest.approx(0.0, abs=1e-9)


def test_orientation_measurement_recovers_pitch_through_the_mounting_rotation() -> None:
    system = load_system("hemispherical", overrides=MOUNT)
    est = DescentEstimator(system, CFG)
    for theta in (-0.4, 0.0, 0.13, 0.7):
        q = sensor_orientation_enu(system, theta)
        s = ImuSample(t=0.0, accel=(0.0, 0.0, 9.8), gyro=(0.0, 0.0, 0.0), orientation=q,
                      orientation_cov=(1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4))
        ori = next(m for m in imu_measurements(s, est.frames, CFG) if m.sensor == "orientation")
        assert ori.theta_measured == pytest.approx(theta, abs=1e-12)
        assert ori.R[0, 0] == pytest.approx(1e-4)


def test_state_layouts_by_mode() -> None:
    full = StateLayout.build(imu=True, baro=True, drag_scale=True, lag=False, disturbance=True,
                             apparent_mass=True)
    assert full.names[:5] == ("altitude", "theta", "u", "w", "q") and full.n == 15
    baro_only = StateLayout.build(imu=False, baro=True, drag_scale=True, lag=False)
    assert not baro_only.has("gyro_bias") and baro_only.has("baro_bias")
    lag = StateLayout.build(imu=True, baro=False, drag_scale=False, lag=True)
    assert lag.names[-5:] == ("lag_uc", "lag_w", "gyro_bias", "accel_bias_x", "accel_bias_z")
    assert not lag.has("baro_bias")
    # the sensor biases come last: the dynamics read only the first `dynamic` states
    assert full.dynamic == 11 and full.names[11:] == ("gyro_bias", "accel_bias_x",
                                                      "accel_bias_z", "baro_bias")
    assert baro_only.dynamic == 6 and lag.dynamic == 7
    with pytest.raises(ValueError, match="sensor biases must come last"):
        _ = StateLayout(("altitude", "theta", "u", "w", "q", "gyro_bias", "log_drag_scale")).dynamic


def test_pade_lag_states_track_the_canopy_velocity_and_delay_the_force() -> None:
    """With model.time_lag = pade the lag states relax to the current canopy velocity with
    time constant tau / 2 and, at equilibrium, leave the dynamics unchanged."""
    system = load_system("cruciform_4to1", overrides={"time_lag": {"tau_s": 0.3}})
    cfg = CFG.with_updates({"model.time_lag": "pade", "model.disturbance_states": False,
                            "model.estimate_apparent_mass": False})
    est = DescentEstimator(system, cfg)
    lo = est.layout
    assert lo.has("lag_uc")
    v0 = system.derived(altitude_m=1000.0).V0
    x = np.zeros(lo.n)
    x[0], x[3] = 1000.0, v0
    x[lo.index("lag_w")] = v0
    d = _derivative(est, x)
    assert d[3] == pytest.approx(0.0, abs=1e-9) and d[lo.index("lag_w")] == pytest.approx(0.0, abs=1e-9)
    x[lo.index("lag_w")] = v0 - 1.0  # lag behind: the derivative closes the gap at 2 / tau
    assert _derivative(est, x)[lo.index("lag_w")] == pytest.approx(2.0 / 0.3)
    # and a lagged (lower) aerodynamic velocity 2 lag - w means less drag: w accelerates
    assert _derivative(est, x)[3] > 0.5
