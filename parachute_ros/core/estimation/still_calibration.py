"""What a descent filter takes from the calibration of the still stretch it starts after
(:mod:`parachute_ros.core.sensors.still_record`; behaviour and figures: docs/real_logs.md).

At the release (the first sample that breaks the still state) the per-sample noise found over
the still samples becomes ``accel.noise_std``, ``gyro.noise_std`` and ``baro.noise_std`` of the
filter's configuration, sensor by sensor, as ``still.calibrate`` says: ``raise`` (the default)
where it is larger than the configured value only (that value stays the floor: in flight, flow
and vibration add to the sensor's own noise; measured in docs/real_logs.md), ``replace``, or
``off``; and never where the user gave the value:

* a noise parameter the user set (the estimator's ``user_noise``: the node's parameters given at
  start with a value other than the default, or changed at runtime; ``estimate --param``);
* the sensor's messages carry their own covariance (the last sample before the release did):
  the filter uses it, not the parameter, so the calibrated value would not be used.

The gyro bias of the stretch is taken in any case (its mean rate,
:mod:`parachute_ros.core.sensors.still_monitor`; the filter's initial gyro bias).
:func:`release_calibration` returns the configuration to use from then on and the report
(``health()["calibration"]``): the status, the values applied and kept with the reason, the
seconds of still samples, the gyro bias, or why nothing was applied. Every number in it is finite.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.sensors.still_record import NOISE_KEYS, StillCalibration

# health()["calibration"] before any release
WAITING = {"status": "waiting", "text": "no still stretch ended yet"}
OFF = {"status": "off", "text": "still.calibrate is off"}
NO_STILL = {"status": "off", "text": "no still state (still.enabled false, or no barometer: imu_only)"}


def initial_report(cfg: EstimatorConfig, *, still_state: bool) -> dict[str, Any]:
    """The report before any release; ``still_state``: the still monitor runs."""
    return dict(OFF if cfg.still.calibrate == "off" else WAITING if still_state else NO_STILL)


def release_calibration(cal: StillCalibration, cfg: EstimatorConfig, *, sensors: Collection[str],
                        user_noise: Collection[str], message_covariance: Mapping[str, bool],
                        gyro_bias: tuple[float | list[float], float] | None = None
                        ) -> tuple[EstimatorConfig, dict[str, Any]]:
    """(configuration from the release on, report) for the still stretch's calibration ``cal``;
    ``sensors``: the fused ones (accel, gyro, baro); ``message_covariance``: by sensor, whether its
    last message gave a covariance (module docstring); ``gyro_bias``: the bias the filter takes
    (rad/s: the pitch axis's, or the three sensor axes') and its std, for the report."""
    new, report = _noise(cal, cfg, sensors=sensors, user_noise=user_noise, message_covariance=message_covariance)
    if gyro_bias is not None:
        value, std = gyro_bias
        values = [value] if isinstance(value, float) else list(value)
        if all(math.isfinite(v) for v in values) and math.isfinite(std):
            report["gyro_bias_rps"], report["gyro_bias_std_rps"] = value, std
            report["text"] += (f"; gyro bias {', '.join(f'{v:.4g}' for v in values)} rad/s (std {std:.2g}) "
                               "from the still stretch's mean rate")
    return new, report


def _noise(cal: StillCalibration, cfg: EstimatorConfig, *, sensors: Collection[str], user_noise: Collection[str],
           message_covariance: Mapping[str, bool]) -> tuple[EstimatorConfig, dict[str, Any]]:
    report: dict[str, Any] = {"still_s": round(cal.seconds, 3)}
    if cfg.still.calibrate == "off":
        return cfg, {**OFF, **report}
    if not cal.ok:
        return cfg, {"status": "not_applied", "text": cal.text + ": the configured noise is kept", **report}
    updates: dict[str, float] = {}
    kept: dict[str, str] = {}
    for sensor in sensors:
        key = NOISE_KEYS[sensor]
        if key not in cal.values:
            continue
        if key in user_noise:
            kept[key] = "given by the user"
        elif message_covariance.get(sensor, False):
            kept[key] = "the messages give their own covariance"
        elif cfg.still.calibrate == "raise" and cal.values[key] <= float(cfg[key]):
            kept[key] = f"the still stretch's {cal.values[key]:.4g} is not above it (still.calibrate raise)"
        else:
            updates[key] = cal.values[key]
    report["segment_s"] = round(cal.segment_s, 3)
    report["found"] = {k: float(v) for k, v in cal.values.items()}
    report["kept"] = kept
    try:
        new = cfg.with_updates(updates) if updates else cfg
    except ConfigError as err:  # a value outside the parameter's range
        return cfg, {"status": "not_applied", "text": f"{err}: the configured noise is kept", **report}
    report["applied"] = {k: float(v) for k, v in updates.items()}
    report["status"] = "applied" if updates else "kept"
    report["text"] = (f"noise from {cal.seconds:.1f} s still: " + (", ".join(
        f"{k} {v:.4g} (was {cfg[k]:.4g})" for k, v in updates.items()) or "nothing replaced")
        + "".join(f"; {k} kept: {why}" for k, why in kept.items()))
    report["how"] = cal.text
    return new, report
