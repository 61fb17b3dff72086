"""Synthetic drop-test bags: simulate with the model, add sensor errors, write a rosbag2.

The descent is integrated by :func:`parachute_ros.core.simulation.simulate.simulate` with
``output_dt_s = 1 / imu_rate``: every IMU sample is a dense-output point of the integrator, and
its specific force and angular rate come from the model's own accelerations (``u_dot``,
``w_dot``, ``q_dot`` columns) at the IMU's lever arm and mounting rotation (core.kinematics,
REP-145 specific force). The barometer reads the standard-atmosphere pressure at the IMU point.
Ground truth is written from the same simulation output, so ``read_truth`` returns exactly the
``simulate`` columns at the truth stamps. Topics, frames and units: ``msg_docs/bags.md``.

With a spin, coning, wind or turbulence option the drop is simulated with the 3-D model and
written with the 3-D truth (:mod:`.synthetic3d`); without, the bag is the planar one.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.bag.cdr import encode_series, template_of
from parachute_ros.bag.messages import (
    FLUID_PRESSURE,
    IMU,
    ODOMETRY,
    VECTOR3_STAMPED,
    fluid_pressure_message,
    imu_message,
    odometry_message,
    vector3_stamped_message,
)
from parachute_ros.bag.synthetic3d import odometry_tail3d, physical_imu3d, sensor_quaternions3d, truth_vectors3d
from parachute_ros.bag.writer import BagWriter, bag_size_bytes
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import (
    gyro_body,
    imu_point_body,
    quaternion_from_matrix,
    rpy_matrix,
    sensor_from_body,
    specific_force_body,
    to_sensor,
)
from parachute_ros.core.model.system import System
from parachute_ros.core.model.wind import WindOptions
from parachute_ros.core.sensors.models import (
    BaroMeasurements,
    ImuMeasurements,
    SensorProfile,
    orientation_with_noise,
    quat_multiply,
    simulate_baro,
    simulate_imu,
)
from parachute_ros.core.simulation.simulate import SimulationOptions, SimulationResult, simulate
from parachute_ros.core.simulation.simulate3d import Options3D, simulate3d

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class DropBagOptions:
    duration_s: float = 60.0  # s, simulated time (less if the ground is reached)
    altitude_m: float = 1000.0  # m MSL, release altitude of the model origin O
    initial_pitch_deg: float = 10.0  # deg, tilt at release
    imu_rate_hz: float | None = None  # Hz, default: the profile's rate
    baro_rate_hz: float | None = None  # Hz, default: the profile's rate
    truth_rate_hz: float = 100.0  # Hz, must divide the IMU rate
    seed: int = 0
    still_s: float = 0.0  # s of the store hanging still at the release altitude before release (t < 0)
    epoch_ns: int = topics.SYNTHETIC_EPOCH_NS  # stamp of simulation time 0, ns since 1970
    storage: str = "mcap"
    force: bool = False
    compress: bool = True
    # 3-D drop (any of these given: the 3-D model and the 3-D truth topics; see .synthetic3d)
    spin_rate_dps: float | None = None  # deg/s about the store's upward axis at release
    coning_deg: float | None = None  # deg, initial tilt out of the plane of the initial pitch
    wind_mps: float | None = None  # m/s, steady horizontal wind
    wind_direction_deg: float = 0.0  # deg, where the wind comes from, clockwise from north
    turbulence_mps: float | None = None  # m/s rms per axis (Gauss-Markov, seeded by ``seed``)

    @property
    def three_d(self) -> bool:
        return any(v is not None for v in (self.spin_rate_dps, self.coning_deg, self.wind_mps, self.turbulence_mps))


@dataclass
class DropBag:
    path: Path
    counts: dict[str, int]
    size_bytes: int
    simulation: SimulationResult
    imu: ImuMeasurements
    baro: BaroMeasurements
    truth_index: NDArray[np.intp]  # indices of the simulation samples written as truth


def physical_imu(system: System, sim: SimulationResult) -> tuple[Array, Array, Array]:
    """True specific force (N, 3) m/s^2, angular rate (N, 3) rad/s in the sensor frame, IMU altitude (N,) m."""
    c = sim.columns
    point = imu_point_body(system)
    f_body = specific_force_body(c["theta"], c["u"], c["w"], c["q"], c["u_dot"], c["w_dot"], c["q_dot"],
                                 point, system.gravity_mps2)
    r = sensor_from_body(system)
    accel = to_sensor(r, f_body).T
    gyro = to_sensor(r, gyro_body(c["q"])).T
    # altitude of a body point (x_P, z_P): h + x_P sin(theta) - z_P cos(theta) (body z points down the axis)
    h_imu = c["altitude"] + point[0] * np.sin(c["theta"]) - point[2] * np.cos(c["theta"])
    return np.ascontiguousarray(accel), np.ascontiguousarray(gyro), h_imu


def sensor_quaternions(system: System, theta: Array) -> Array:
    """(N, 4) orientation (x, y, z, w) of the IMU sensor frame in ENU."""
    q_tilt = np.column_stack([np.zeros_like(theta), np.sin(-0.5 * theta), np.zeros_like(theta), np.cos(-0.5 * theta)])
    q_mount = np.asarray(quaternion_from_matrix(rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))))
    return quat_multiply(q_tilt, np.tile(q_mount, (theta.size, 1)))


def _on_grid(sim: SimulationResult, dt: float) -> int:
    t = sim.t
    k = np.round(t / dt)
    return int(np.count_nonzero(np.abs(t - k * dt) < 1e-9 * max(1.0, float(t[-1]))))


def _imu_tail(meas: ImuMeasurements, quats: Array | None, ori_sigma: float) -> Array:
    n = meas.accel.shape[0]
    tail = np.zeros((n, 37))
    if quats is None:
        tail[:, 3] = 1.0
        tail[:, 4] = -1.0
    else:
        tail[:, 0:4] = quats
        tail[:, [4, 8, 12]] = ori_sigma**2
    tail[:, 13:16] = meas.gyro
    tail[:, [16, 20, 24]] = meas.gyro_variance
    tail[:, 25:28] = meas.accel
    tail[:, [28, 32, 36]] = meas.accel_variance
    return tail


def _odometry_tail(c: dict[str, Array]) -> Array:
    n = c["t"].size
    tail = np.zeros((n, 85))
    tail[:, 0], tail[:, 2] = c["x_e"], c["altitude"]
    tail[:, 4], tail[:, 6] = np.sin(-0.5 * c["theta"]), np.cos(-0.5 * c["theta"])
    tail[:, 43], tail[:, 45] = c["u"], -c["w"]  # velocity of O in the store frame S = (u, 0, -w)
    tail[:, 47] = -c["q"]  # angular velocity in S = (0, -q, 0)
    return tail


def _truth_vectors(c: dict[str, Array]) -> dict[str, Array]:
    lateral = c["u"] * np.cos(c["theta"]) + c["w"] * np.sin(c["theta"])  # x_E dot (east +)
    values = dict(c, lateral_velocity=lateral)
    out = {}
    for topic, names in topics.TRUTH_VECTORS.items():
        out[topic] = np.column_stack([values[n] if n is not None else np.zeros_like(c["t"]) for n in names])
    return out


def _ns(epoch_ns: int, t_s: Array) -> NDArray[np.int64]:
    return epoch_ns + np.round(np.asarray(t_s) * 1e9).astype(np.int64)


STILL_ZERO = ("theta", "alpha", "u", "w", "q", "u_dot", "w_dot", "q_dot", "speed", "descent_rate",
              # the 3-D model's: no spin, no rates, no ground velocity, upright (orientation below)
              "v", "p", "r", "v_dot", "p_dot", "r_dot", "roll", "spin_rate", "east_velocity", "north_velocity",
              "orientation_x", "orientation_y", "orientation_z")
STILL_ONE = ("orientation_w",)  # the upright store frame in ENU: the identity quaternion


def with_still(cols: dict[str, Array], still_s: float, dt: float) -> dict[str, Array]:
    """The simulation columns with ``still_s`` of the store hanging still before release (t < 0:
    upright, no velocity, no rate, no spin, at the release altitude; other columns as at release)."""
    if not math.isfinite(still_s) or still_s < 0.0:
        raise ConfigError(f"make-bag: still_s must be a number of seconds >= 0, got {still_s!r}")
    k = round(still_s / dt)
    if k == 0:
        return cols
    out = {}
    for name, v in cols.items():
        if name == "t":
            head = (np.arange(k) - k) * dt + v[0]
        elif name in STILL_ZERO:
            head = np.zeros(k)
        elif name in STILL_ONE:
            head = np.ones(k)
        elif name == "airspeed" and "wind_east" in cols:  # the air moving past the hanging store
            head = np.full(k, math.sqrt(float(cols["wind_east"][0]) ** 2 + float(cols["wind_north"][0]) ** 2
                                        + float(cols["wind_up"][0]) ** 2))
        else:
            head = np.full(k, v[0])
        out[name] = np.concatenate([head, v])
    return out


def make_drop_bag(system: System, profile: SensorProfile, out: str | Path, options: DropBagOptions) -> DropBag:
    """Simulate a drop and write it as a bag (see the module docstring)."""
    imu_rate = options.imu_rate_hz or profile.imu.rate_hz
    baro_rate = options.baro_rate_hz or profile.baro.rate_hz
    rates = (("imu_rate_hz", imu_rate), ("baro_rate_hz", baro_rate), ("truth_rate_hz", options.truth_rate_hz))
    for name, value in rates:
        if not math.isfinite(value) or value <= 0.0:
            raise ConfigError(f"make-bag: {name} must be a positive number, got {value!r}")
    step = imu_rate / options.truth_rate_hz
    if abs(step - round(step)) > 1e-9 or round(step) < 1:
        raise ConfigError(f"make-bag: truth rate {options.truth_rate_hz:g} Hz must divide the IMU rate {imu_rate:g} Hz")
    dt = 1.0 / imu_rate
    sim_opts = SimulationOptions(duration_s=options.duration_s, altitude_m=options.altitude_m,
                                 initial_pitch_deg=options.initial_pitch_deg, output_dt_s=dt)
    sim = simulate3d(system, sim_opts, _options3d(options)) if options.three_d else simulate(system, sim_opts)
    n = _on_grid(sim, dt)
    cols = with_still({k: v[:n] for k, v in sim.columns.items()}, options.still_s, dt)
    n = cols["t"].size
    grid = SimulationResult(cols, sim.derived, sim.system, sim.options, sim.hit_ground, sim.rhs_evaluations, sim.notes)
    accel, gyro, h_imu = physical_imu3d(system, cols) if options.three_d else physical_imu(system, grid)
    t = cols["t"]
    imu = simulate_imu(t, accel, gyro, profile.imu, rate_hz=imu_rate, seed=options.seed)
    quats = None
    if profile.imu.has_orientation:
        truth_q = sensor_quaternions3d(system, cols) if options.three_d else sensor_quaternions(system, cols["theta"])
        quats = orientation_with_noise(truth_q, profile.imu.orientation_noise_rad, seed=options.seed)
    t_baro = float(t[0]) + np.arange(0.0, float(t[-1] - t[0]) + 1e-12, 1.0 / baro_rate)
    baro = simulate_baro(t, atmosphere.pressure_clamped(h_imu), t_baro, profile.baro, seed=options.seed)
    truth_index = np.arange(0, n, round(step))
    truth = {k: v[truth_index] for k, v in cols.items()}

    with BagWriter(out, storage=options.storage, force=options.force, compress=options.compress) as w:
        _metadata(w, system, profile, options, imu, baro, imu_rate, baro_rate)
        for topic, msgtype in ((topics.IMU_TOPIC, IMU), (topics.BARO_TOPIC, FLUID_PRESSURE),
                               (topics.TRUTH_ODOMETRY, ODOMETRY)):
            w.add_topic(topic, msgtype)
        ns_imu = _ns(options.epoch_ns, imu.stamps_s)
        imu_tail = _imu_tail(imu, quats, profile.imu.orientation_noise_rad)
        w.write_many(topics.IMU_TOPIC, ns_imu.tolist(),
                     encode_series(template_of(imu_message(0, topics.IMU_FRAME)), ns_imu, imu_tail))
        ns_baro = _ns(options.epoch_ns, baro.stamps_s)
        baro_tail = np.column_stack([baro.pressure_pa, np.full(baro.pressure_pa.size, baro.variance_pa2)])
        w.write_many(topics.BARO_TOPIC, ns_baro.tolist(), encode_series(
            template_of(fluid_pressure_message(0, topics.BARO_FRAME)), ns_baro, baro_tail))
        ns_truth = _ns(options.epoch_ns, truth["t"])
        odo = odometry_tail3d(truth) if options.three_d else _odometry_tail(truth)
        w.write_many(topics.TRUTH_ODOMETRY, ns_truth.tolist(), encode_series(
            template_of(odometry_message(0, topics.WORLD_FRAME, topics.ORIGIN_FRAME)), ns_truth, odo))
        vec_template = template_of(vector3_stamped_message(0, topics.WORLD_FRAME))
        origin_template = template_of(vector3_stamped_message(0, topics.ORIGIN_FRAME))
        vectors = truth_vectors3d(truth) if options.three_d else _truth_vectors(truth)
        for topic, values in vectors.items():
            w.add_topic(topic, VECTOR3_STAMPED)
            tmpl = origin_template if topic in topics.TRUTH_ACCEL_VECTORS_3D else vec_template
            w.write_many(topic, ns_truth.tolist(), encode_series(tmpl, ns_truth, values))
        imu_template = template_of(vector3_stamped_message(0, topics.IMU_FRAME))
        for topic, bias in ((topics.TRUTH_ACCEL_BIAS, imu.accel_bias), (topics.TRUTH_GYRO_BIAS, imu.gyro_bias)):
            w.add_topic(topic, VECTOR3_STAMPED)
            w.write_many(topic, ns_truth.tolist(), encode_series(imu_template, ns_truth, bias[truth_index]))
        counts = dict(w.counts)
    path = Path(out)
    return DropBag(path=path, counts=counts, size_bytes=bag_size_bytes(path), simulation=grid, imu=imu, baro=baro,
                   truth_index=truth_index)


_OPTIONS_3D = ("spin_rate_dps", "coning_deg", "wind_mps", "wind_direction_deg", "turbulence_mps")


def _options_dict(options: DropBagOptions) -> dict[str, object]:
    """The options as recorded in the metadata; a planar bag's record is the one without the
    3-D fields (unchanged from before the 3-D model)."""
    out = asdict(options)
    if not options.three_d:
        for key in _OPTIONS_3D:
            out.pop(key)
    return out


def _options3d(options: DropBagOptions) -> Options3D:
    wind = WindOptions(speed_mps=options.wind_mps or 0.0, direction_deg=options.wind_direction_deg,
                       turbulence_mps=options.turbulence_mps or 0.0, seed=options.seed)
    return Options3D(spin_rate_dps=options.spin_rate_dps or 0.0, coning_deg=options.coning_deg or 0.0, wind=wind)


def _metadata(w: BagWriter, system: System, profile: SensorProfile, options: DropBagOptions, imu: ImuMeasurements,
              baro: BaroMeasurements, imu_rate: float, baro_rate: float) -> None:
    draws = {
        "accel_bias_t0_mps2": imu.accel_bias[0].tolist(), "gyro_bias_t0_radps": imu.gyro_bias[0].tolist(),
        "accel_scale_factor": imu.accel_scale.tolist(), "gyro_scale_factor": imu.gyro_scale.tolist(),
        "baro_offset_pa": baro.offset_pa,
    }
    entries = {
        "generator": "parachute-ros make-bag", "epoch_ns": str(options.epoch_ns), "system": system.name,
        "apparent_mass": system.apparent_mass.label, "sensors": profile.name, "imu_device": profile.imu.name,
        "baro_device": profile.baro.name, "seed": str(options.seed), "imu_rate_hz": f"{imu_rate:g}",
        "baro_rate_hz": f"{baro_rate:g}", "imu_position_m": json.dumps(list(system.imu.position_m)),
        "imu_mounting_rpy_deg": json.dumps(list(system.imu.mounting_rpy_deg)),
        "options": json.dumps(_options_dict(options)), "sensor_draws": json.dumps(draws),
    }
    for key, value in entries.items():
        w.set_custom_data(f"parachute_ros.{key}", value)
