"""What ``estimate`` does for real logs: the sensors (given or calibrated from the log), the flight
phases, and the per-phase figures.

* ``--sensors FILE`` (a profile, e.g. written by ``calibrate``): its noise, bias random walks and
  ranges become estimator parameters, its ``calibration`` section's mounting the systems' IMU
  mounting and its gyro bias is removed from the rates. Without it, the same calibration runs
  on the log itself (:mod:`parachute_ros.core.sensors.calibration`, ``--no-calibrate`` to skip); the
  per-sample noise used is the larger of the sensor's own (still segment) and the residual
  noise in the steady descent phases (second differences): in flight the readings also carry
  flow and vibration the model does not represent. A ``--param`` given on the command line wins.
  The filters do not calibrate again at the release of a still store (``still.calibrate`` off,
  core/estimation/still_calibration.py: the log's calibration covers its still segment already;
  ``--no-calibrate``: none at all) unless ``--param still.calibrate=raise`` (or ``replace``) is given.
* phases (:mod:`parachute_ros.core.evaluation.phases`): apogee, main deployment and landing from the
  barometer, the IMU and the logger's state; each steady phase is estimated by a fresh filter
  with the system of its phase (:mod:`parachute_ros.core.model.system_phases`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from parachute_ros.cli.calibrate import calibrate_series, report
from parachute_ros.cli.flight import in_flight_noise
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.evaluation.phases import Flight
from parachute_ros.core.model.kinematics import rpy_matrix
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.calibration import Calibration, estimator_updates
from parachute_ros.core.sensors.calibration_file import load_sensors_file, profile_updates
from parachute_ros.core.sensors.series import ImuColumns, SampleSeries


def _with_mounting(system: System, rpy: list[float]) -> System:
    rpy3 = (float(rpy[0]), float(rpy[1]), float(rpy[2]))
    return dataclasses.replace(system, imu=dataclasses.replace(system.imu, mounting_rpy_deg=rpy3))


def _same_symmetry_axis(a: tuple[float, ...] | list[float], b: list[float], max_deg: float = 10.0) -> bool:
    za, zb = (rpy_matrix(*np.radians(np.asarray(m, dtype=float)))[2] for m in (a, b))
    return bool(np.degrees(np.arccos(np.clip(float(za @ zb), -1.0, 1.0))) <= max_deg)


def _without_gyro_bias(series: SampleSeries, bias: list[float]) -> SampleSeries:
    imu = dataclasses.replace(series.imu, gyro=series.imu.gyro - np.asarray(bias, dtype=float))
    assert isinstance(imu, ImuColumns)
    return dataclasses.replace(series, imu=imu)


def apply_sensors(args: Any, series: SampleSeries, cfg: EstimatorConfig, systems: list[System],
                  flight: Flight | None, epoch_s: float
                  ) -> tuple[SampleSeries, EstimatorConfig, list[System], dict[str, Any]]:
    """The series, configuration and systems with the sensors applied (module docstring), and
    what was applied (for summary.json)."""
    given = {item.split("=", 1)[0].strip() for item in args.param}
    if "still.calibrate" not in given:  # the log's calibration (or none): not again at a release
        cfg = cfg.with_updates({"still.calibrate": "off"})
    user_mounting = any(o.split("=", 1)[0].strip().startswith("imu.mounting_rpy_deg") for o in args.overrides)
    info: dict[str, Any] = {}
    rate = (1.0 / float(np.median(np.diff(series.imu.t)))) if series.imu.t.size > 1 else None
    if args.sensors:
        profile, calib = load_sensors_file(args.sensors)
        updates = profile_updates(profile, imu_rate_hz=rate)
        mounting, bias = calib.get("mounting_rpy_deg"), calib.get("gyro_bias_rps")
        info["source"] = f"--sensors {args.sensors}"
        for name, std in dict(calib.get("in_flight_noise_std") or {}).items():
            key = f"{name}.noise_std"
            if isinstance(std, int | float) and math.isfinite(std) and std > updates.get(key, 0.0):
                updates[key] = float(std)
                info.setdefault("in_flight_noise", {})[key] = float(std)
    elif not args.no_calibrate:
        cal: Calibration = calibrate_series(series, epoch_s=epoch_s)
        updates = estimator_updates(cal)
        for name, std in in_flight_noise(series, flight).items():
            key = f"{name}.noise_std"
            if key in updates and std > updates[key]:
                updates[key] = std
                info.setdefault("in_flight_noise", {})[key] = std
        mounting = list(cal.mounting_rpy_deg) if cal.mounting_rpy_deg is not None else None
        bias = list(cal.gyro_bias_rps) if cal.gyro_bias_rps is not None else None
        info["source"] = "the log itself (parachute-ros calibrate)"
        info["report"] = report(cal, epoch_s=epoch_s)
    else:
        return series, cfg, systems, {"source": "none (--no-calibrate)"}
    updates = {k: v for k, v in updates.items() if k not in given}
    if cfg.mode == "baro_only":
        updates = {k: v for k, v in updates.items() if k.startswith("baro.")}
        mounting = bias = None
    info["parameters"] = updates
    cfg = cfg.with_updates(updates)
    if mounting is not None and not user_mounting and series.imu.t.size:
        if args.sensors or not _same_symmetry_axis(systems[0].imu.mounting_rpy_deg, mounting):
            systems = [_with_mounting(s, mounting) for s in systems]
            info["imu.mounting_rpy_deg"] = mounting
        else:  # the system's own mounting agrees on the symmetry axis: its pitch axis is kept
            info["imu.mounting_rpy_deg"] = "the system's (the log agrees on the symmetry axis)"
    if bias is not None and series.imu.t.size:
        series = _without_gyro_bias(series, bias)
        info["gyro_bias_removed_rps"] = bias
    return series, cfg, systems, info
