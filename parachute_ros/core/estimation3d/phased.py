"""The 3-D filter phase by phase on a real log: a fresh filter per steady window, its noise
matched to the phase's innovations.

:func:`run_phases` runs :func:`.offline.estimate` (the filter and the Fusion AHRS baseline on the
same samples) on the samples of every steady window of a
:class:`~parachute_ros.core.evaluation.phases.Flight`, re-initialised at the start of each, with
the system of its phase and the calibrated per-sample sensor noise (:class:`Noise3D`).
Saturated IMU samples (an axis at or beyond the calibrated limit) and pressure spikes
(:mod:`parachute_ros.core.sensors.spikes`) are left out, counted.

Per phase, two facts of the data set the filter's model error and the mounting's sign:

* **the model error from the data** (:func:`model_error_from_data`): the canopy-store model
  does not predict a section tumbling on a shock cord or the centripetal force of an IMU off
  the spin axis; the phase's own angular-acceleration steps (gyro differences, their sensor
  noise removed) and the accelerometer's deviation from its 2 s running median (its noise
  removed) are the largest model error a model that predicts nothing of them would make, and
  the starting ``rate_psd`` and ``accel_model_std`` (never below the defaults);
* **the hanging direction** (:func:`hanging_system`): in a steady descent the mean specific
  force points along the line, towards the canopy. The pad's specific force (the calibration's
  mounting) is the airframe axis only up to the launch rail's tilt (the FIRM mains hang 2-8 deg
  from it, the nose cone 17 deg), and a section may hang the other way up (a nose cone hangs tip
  down): a phase whose mean specific force shows its axis has the store's +z set along it.

* **the port error from the data** (``port_error=True``, off by default,
  :func:`.port_error.port_error_from_data`): the pressure's departure from a smooth descent
  (the flow over the static port of a swinging, tumbling section: coloured, 0.1-1 Hz) as a
  first-order Gauss-Markov process; its time constant and stationary std make the filter's
  barometer offset that process (``baro_bias_tau_s``, ``baro_bias_std``), so the filter
  neither follows the port error into its altitude and descent rate nor has to inflate the
  white noise to cover it.

* **the lever arm from the data** (``lever_arm=True``, off by default, :mod:`.lever_arm`): the
  IMU's position from the point the section turns about (0.1-0.5 m on the FIRM sections, against
  the system files' 2.5-4.5 m from O), set as the model's IMU point.

Adaptive noise (``adaptive=True``, bounded innovation-based covariance matching as
:mod:`parachute_ros.core.evaluation.adaptive`): the median NIS of the phase is brought to the
chi-square median, ``iterations`` rounds. The barometer's NIS scales its variance; the IMU's
(accelerometer and gyro fused together, 6 dof) scales the filter's *model-error* variances,
:data:`MODEL_ERROR_FIELDS`, not the sensors' noise: a tumbling store is a model error, not a
noisier gyro, and inflating the gyro's variance would leave the rates to the model. Both scales
are bounded to [0.25, 100] (the planar path's bounds): at the bound the misfit stays visible.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.config import Config3D
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.lever_arm import LeverArm, lever_arm_from_data, with_lever_arm
from parachute_ros.core.estimation3d.offline import Inputs3D, estimate
from parachute_ros.core.estimation3d.outputs import descent_rate_std
from parachute_ros.core.estimation3d.port_error import PortError, port_error_from_data
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.evaluation.adaptive import bounded, nis_scale
from parachute_ros.core.evaluation.phases import Flight, Phase, running_median
from parachute_ros.core.model.kinematics import rpy_matrix
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.calibration import rpy_from_rows
from parachute_ros.core.sensors.spikes import SPIKE_MAX_S, SPIKE_WINDOW_S, SpikeDetector

Array = NDArray[np.float64]
MODEL_ERROR_FIELDS = ("rate_psd", "velocity_psd", "accel_model_std")
ALIGN_MIN_G = 0.9  # |mean specific force| / g from which a phase shows the axis it hangs along
HANG_MIN_G = 0.5  # ... below which it does not show which way up it hangs


@dataclass(frozen=True, kw_only=True)
class Noise3D:
    """Per-sample sensor noise (1 sigma) used where the messages give no covariance, and the
    limits of the samples fused."""

    accel_std: float  # m/s^2
    gyro_std: float  # rad/s
    baro_std: float  # Pa
    accel_limit_mps2: float = 0.0  # an axis at or beyond: saturated, left out (0: off)
    gyro_limit_rps: float = 0.0
    spike_pa: float = 0.0  # pressure spike threshold (spikes.py; 0: off)


@dataclass(frozen=True)
class PhaseRun:
    phase: Phase
    system: System
    cfg: Config3D  # the phase's filter options (after adaptation)
    cols: dict[str, Array]  # offline.estimate's columns and descent_rate_std_mps
    summary: dict[str, Any]  # offline.estimate's summary
    nis: dict[str, Array]  # imu (6 dof), baro (1 dof), per fused sample
    scales: dict[str, float]  # adapted variance scales: imu_model_error, baro
    left_out: dict[str, int]  # saturated, pressure_spike
    model_error_from_data: dict[str, float]  # rate_psd, accel_model_std (model_error_from_data)
    hanging: str | None  # the mounting set from the phase's hanging direction: aligned, turned (hanging_system)
    port_error: PortError | None = None  # the barometer's port error found in the phase (modelled when
    # cfg.baro_bias_tau_s > 0)
    lever_arm: LeverArm | None = None  # the IMU's lever arm found in the phase (used when the system's IMU
    # point is it: imu_point_body(system) == R_sb^T r_sensor_m)


def phase_inputs(inputs: Inputs3D, a: float, b: float, noise: Noise3D,
                 baro_scale: float = 1.0) -> tuple[Inputs3D, dict[str, int]]:
    """The samples stamped in [a, b] (s), saturated IMU samples and pressure spikes removed;
    the barometer variance times ``baro_scale``."""
    si = (inputs.t_imu >= a) & (inputs.t_imu <= b)
    sb = (inputs.t_baro >= a) & (inputs.t_baro <= b)
    with np.errstate(invalid="ignore"):
        sat = np.zeros(inputs.t_imu.size, dtype=bool)
        for values, limit in ((inputs.accel, noise.accel_limit_mps2), (inputs.gyro, noise.gyro_limit_rps)):
            if limit > 0.0:
                sat |= np.max(np.abs(values), axis=1) >= limit
    spikes = np.zeros(inputs.t_baro.size, dtype=bool)
    if noise.spike_pa > 0.0 and np.any(sb):
        det = SpikeDetector(threshold_pa=noise.spike_pa, window_s=SPIKE_WINDOW_S, max_s=SPIKE_MAX_S)
        spikes[sb] = det.scan(inputs.t_baro[sb], inputs.pressure[sb])
    left = {"saturated": int(np.count_nonzero(si & sat)), "pressure_spike": int(np.count_nonzero(spikes))}
    si &= ~sat
    sb &= ~spikes
    part = Inputs3D(t_imu=inputs.t_imu[si], accel=np.ascontiguousarray(inputs.accel[si]),
                    gyro=np.ascontiguousarray(inputs.gyro[si]), accel_var=inputs.accel_var[si],
                    gyro_var=inputs.gyro_var[si], t_baro=inputs.t_baro[sb], pressure=inputs.pressure[sb],
                    baro_var=inputs.baro_var[sb] * baro_scale)
    return part, left


def model_error_from_data(part: Inputs3D) -> tuple[float, float]:
    """(rate_psd rad/s^2/sqrt(Hz), accel_model_std m/s^2) of the phase's samples (module
    docstring): medians over the three axes, the per-sample sensor variances removed."""
    t = part.t_imu
    dt = float(np.median(np.diff(t)))
    step_var = np.var(np.diff(part.gyro, axis=0), axis=0) - 2.0 * float(np.median(part.gyro_var))
    rate_psd = math.sqrt(max(float(np.median(step_var)), 0.0) / dt)
    dev = part.accel - np.column_stack([running_median(t, part.accel[:, j], 2.0) for j in range(3)])
    acc_var = np.var(dev, axis=0) - float(np.median(part.accel_var))
    return rate_psd, math.sqrt(max(float(np.median(acc_var)), 0.0))


def hanging_system(system: System, accel: Array, g: float) -> tuple[System, str | None]:
    """(``system`` with the store's +z set from the mean specific force ``accel`` (N, 3), sensor
    axes, m/s^2, of a steady phase, and how: ``aligned``, ``turned`` or None; module docstring).
    ``aligned``: the mean is at least :data:`ALIGN_MIN_G` g (the section hangs steadily along
    one body direction; spinning about it averages the tilt's lateral part out): +z is turned
    onto it by the smallest rotation, which keeps the pitch axis as near as it can be.
    ``turned``: the mean is between :data:`HANG_MIN_G` and :data:`ALIGN_MIN_G` g and points along
    store -z: the mounting turned 180 deg about the store x axis."""
    r = rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))  # rows: store axes in sensor axes
    mean = np.mean(accel, axis=0)
    norm = float(np.linalg.norm(mean))
    c = float(r[2] @ mean) / norm if norm > 0.0 else 1.0
    if norm >= ALIGN_MIN_G * g and c < 1.0 - 1e-12:
        axis = np.cross(r[2], mean / norm)
        s = float(np.linalg.norm(axis))
        axis = r[0] if s < 1e-9 else axis / s  # exactly opposite: about the store x axis
        k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        rot = np.eye(3) + s * k + (1.0 - c) * (k @ k)  # Rodrigues: r[2] onto the mean's direction
        rows, how = r @ rot.T, "aligned"
    elif norm >= HANG_MIN_G * g and c < 0.0:
        rows, how = np.diag([1.0, -1.0, -1.0]) @ r, "turned"
    else:
        return system, None
    rpy = rpy_from_rows(rows)
    return dataclasses.replace(system, imu=dataclasses.replace(system.imu, mounting_rpy_deg=rpy)), how


def with_model_error_scale(cfg: Config3D, scale: float) -> Config3D:
    """``cfg`` with the variances of :data:`MODEL_ERROR_FIELDS` times ``scale``."""
    k = math.sqrt(scale)
    return dataclasses.replace(cfg, rate_psd=cfg.rate_psd * k, velocity_psd=cfg.velocity_psd * k,
                               accel_model_std=cfg.accel_model_std * k)


def _adapt(system: System, part: Inputs3D, cfg: Config3D, iterations: int) -> tuple[Config3D, float, float]:
    """(phase options, model-error scale, barometer scale) after ``iterations`` rounds of
    covariance matching (module docstring)."""
    k_imu = k_baro = 1.0
    cfg_k = cfg
    for _ in range(iterations):
        est = Estimator3D(system, cfg_k)
        scaled = dataclasses.replace(part, baro_var=part.baro_var * k_baro)
        run = run_compiled(est, scaled.t_imu, scaled.accel, scaled.gyro, scaled.accel_var, scaled.gyro_var,
                           scaled.t_baro, scaled.pressure, scaled.baro_var)
        si, sb = nis_scale(run.nis["imu"], 6), nis_scale(run.nis["baro"], 1)
        if si is not None:
            k_imu = bounded(k_imu * si)
        if sb is not None:
            k_baro = bounded(k_baro * sb)
        cfg_k = with_model_error_scale(cfg, k_imu)
    return cfg_k, k_imu, k_baro


def run_phases(inputs: Inputs3D, flight: Flight, default: System, systems: Mapping[str, System], cfg: Config3D,
               noise: Noise3D, *, adaptive: bool = True, iterations: int = 3,
               port_error: bool = False, lever_arm: bool = False) -> list[PhaseRun]:
    """One :class:`PhaseRun` per steady phase with samples (stamps of ``inputs``); with
    ``port_error`` the barometer offset is the phase's Gauss-Markov port error (module docstring;
    found and reported either way); with ``lever_arm`` the IMU point is the phase's lever arm about
    the point its section turns about (:mod:`.lever_arm`; found and reported either way)."""
    out: list[PhaseRun] = []
    for phase in flight.steady():
        assert phase.steady is not None
        part, left = phase_inputs(inputs, *phase.steady, noise)
        if part.t_imu.size < 20 or part.t_baro.size < 1:
            continue
        system, hanging = hanging_system(systems.get(phase.name, default), part.accel,
                                        default.gravity_mps2)
        lever = lever_arm_from_data(part.t_imu, part.accel, part.gyro)
        if lever_arm and lever is not None:
            system = with_lever_arm(system, lever.r_sensor_m)
        d_rate, d_accel = model_error_from_data(part)
        cfg_p = dataclasses.replace(cfg, rate_psd=max(cfg.rate_psd, d_rate),
                                    accel_model_std=max(cfg.accel_model_std, d_accel))
        port = port_error_from_data(part.t_baro, part.pressure)  # reported either way
        if port_error and port is not None:
            cfg_p = dataclasses.replace(cfg_p, baro_bias_tau_s=port.tau_s, baro_bias_std=port.std_pa)
        cfg_k, k_imu, k_baro = _adapt(system, part, cfg_p, iterations) if adaptive else (cfg_p, 1.0, 1.0)
        part = dataclasses.replace(part, baro_var=part.baro_var * k_baro)
        cols, summary, run = estimate(system, part, cfg=cfg_k)
        cols["descent_rate_std_mps"] = descent_rate_std(run.x, run.P)
        scales = {"imu_model_error": k_imu, "baro": k_baro} if adaptive else {}
        out.append(PhaseRun(phase, system, cfg_k, cols, summary, dict(run.nis), scales, left,
                            {"rate_psd": d_rate, "accel_model_std": d_accel}, hanging, port, lever))
    if not out:
        raise ValueError("estimate3d: no samples in any steady phase")
    return out
