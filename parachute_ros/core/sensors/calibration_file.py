"""The sensors YAML ``parachute-ros calibrate`` writes, and what the estimator takes from one.

The file is a sensor profile (the layout of ``config/sensors/*.yaml``, loadable by
:func:`~.sensors.load_sensor_profile`: noise densities, ranges, rates) with one more section,
``calibration``, holding what a profile has no field for: the still segment used, the IMU
mounting (``mounting_rpy_deg``, the system file's ``imu.mounting_rpy_deg``), the symmetry and
pitch axes, the gyro bias (rad/s, sensor axes), the residual noise in the steady descent
phases (``in_flight_noise_std``) and, per finding, how it was found.

:func:`profile_updates` maps any sensor profile onto estimator parameters: per-sample noise at
the log's rate (``accel.noise_std``, ``gyro.noise_std``, ``baro.noise_std``), bias random walks
(``process_noise.*_bias``, when given), saturation just below each range.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.sensors.calibration import Calibration, estimator_updates
from parachute_ros.core.sensors.models import SensorProfile, baro_variance, load_sensor_profile, sample_variance
from parachute_ros.core.validate import read_yaml


def calibration_document(cal: Calibration, *, source: str, in_flight_noise: dict[str, float] | None = None
                         ) -> dict[str, Any]:
    """The sensors YAML mapping of a calibration (see the module docstring); ``in_flight_noise``:
    per-sample residual std over the steady descent phases (accel m/s^2, gyro rad/s, baro Pa),
    which ``estimate --sensors`` uses where it is larger than the sensor's own."""
    imu: dict[str, Any] = {"name": "calibrated IMU", "datasheet": f"calibrated from {source}"}
    if cal.imu_rate_hz:
        imu["rate_hz"] = round(cal.imu_rate_hz, 4)
        imu["accel"] = {"noise_density": cal.accel_density or 0.0, "range": cal.accel_limit_mps2 or 0.0}
        imu["gyro"] = {"noise_density": cal.gyro_density or 0.0, "range": cal.gyro_limit_rps or 0.0}
    baro: dict[str, Any] = {"name": "calibrated barometer", "datasheet": f"calibrated from {source}"}
    if cal.baro_rate_hz:
        baro["rate_hz"] = round(cal.baro_rate_hz, 4)
        baro["noise_pa"] = cal.baro_noise_pa or 0.0
    calib: dict[str, Any] = {"source": source, "how": dict(cal.how), "notes": list(cal.notes)}
    if cal.still_s is not None:
        calib["still_segment_s"] = list(cal.still_s)
    if cal.mounting_rpy_deg is not None:
        calib.update(mounting_rpy_deg=list(cal.mounting_rpy_deg), symmetry_axis=cal.symmetry_axis,
                     pitch_axis=cal.pitch_axis)
    if cal.gyro_bias_rps is not None:
        calib.update(gyro_bias_rps=list(cal.gyro_bias_rps), gyro_bias_std_rps=cal.gyro_bias_std_rps)
    if in_flight_noise:
        calib["in_flight_noise_std"] = dict(in_flight_noise)
    return {"name": "calibrated", "description": f"sensors calibrated from {source} by parachute-ros calibrate",
            "imu": imu, "baro": baro, "calibration": calib}


def write_calibration(path: Path, cal: Calibration, *, source: str,
                      in_flight_noise: dict[str, float] | None = None) -> None:
    doc = calibration_document(cal, source=source, in_flight_noise=in_flight_noise)
    path.write_text("# written by parachute-ros calibrate; a sensor profile (config/sensors layout) plus\n"
                    "# the calibration section (mounting, gyro bias, how each value was found)\n"
                    + yaml.safe_dump(doc, sort_keys=False))


def profile_updates(profile: SensorProfile, *, imu_rate_hz: float | None = None,
                    baro_rate_hz: float | None = None) -> dict[str, Any]:
    """Estimator parameters of a sensor profile at the given sample rates (default: the profile's)."""
    out: dict[str, Any] = {}
    imu_rate = imu_rate_hz or profile.imu.rate_hz
    if profile.imu.accel.noise_density > 0.0:
        out["accel.noise_std"] = math.sqrt(sample_variance(profile.imu.accel, imu_rate))
    if profile.imu.gyro.noise_density > 0.0:
        out["gyro.noise_std"] = math.sqrt(sample_variance(profile.imu.gyro, imu_rate))
    if profile.baro.noise_pa > 0.0:
        out["baro.noise_std"] = math.sqrt(baro_variance(profile.baro))
    if profile.imu.gyro.bias_random_walk > 0.0:
        out["process_noise.gyro_bias"] = profile.imu.gyro.bias_random_walk
    if profile.imu.accel.bias_random_walk > 0.0:
        out["process_noise.accel_bias"] = profile.imu.accel.bias_random_walk
    if profile.imu.accel.range > 0.0:
        out["accel.saturation_mps2"] = profile.imu.accel.range * (1.0 - 1e-4)
    if profile.imu.gyro.range > 0.0:
        out["gyro.saturation_rps"] = profile.imu.gyro.range * (1.0 - 1e-4)
    del baro_rate_hz  # the barometer noise is per sample, not a density
    return out


def load_sensors_file(source: str | Path) -> tuple[SensorProfile, dict[str, Any]]:
    """A sensor profile and its ``calibration`` section ({} when it has none)."""
    profile = load_sensor_profile(source)
    path = Path(source)
    if not path.is_file():
        return profile, {}
    calib = read_yaml(path).get("calibration", {})
    if not isinstance(calib, dict):
        raise ConfigError(f"{path}: calibration: expected a mapping, got {calib!r}")
    mounting = calib.get("mounting_rpy_deg")
    if mounting is not None and (not isinstance(mounting, list) or len(mounting) != 3
                                 or not all(isinstance(v, int | float) and math.isfinite(v) for v in mounting)):
        raise ConfigError(f"{path}: calibration.mounting_rpy_deg: expected 3 finite numbers (deg), got {mounting!r}")
    return profile, calib


__all__ = ["calibration_document", "estimator_updates", "load_sensors_file", "profile_updates",
           "write_calibration"]
