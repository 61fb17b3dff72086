"""The per-run draws of a synthetic sensor model as values of the filter's states.

``parachute-ros make-bag`` records what its sensor model drew for the run (metadata key
``parachute_ros.sensor_draws``, :mod:`parachute_ros.bag.synthetic`): turn-on biases and scale
factors per sensor axis, the barometer offset. Some of them are constants that no measurement of
one run separates from the state (the gyro scale factor, the barometer offset, the accelerometer
x bias in a steady descent), so a per-run NEES is not chi-square distributed; conditioned on
their true values it is again (:func:`.consistency.conditional_on_draws`, used by
:func:`.offline.summarize`). This module maps the recorded draws to the states that carry them:

* ``gyro_scale``: the scale error of the body-y (pitch) rate reading,
  (R_bs diag(s) R_sb)[1, 1] with R_sb the mounting rotation body -> sensor;
* ``baro_bias``: the barometer offset, Pa;
* ``accel_bias_x``: the body-x component of the accelerometer bias, m/s^2: its path (turn-on
  value + random walk) from the truth topic ``/truth/accel_bias`` when the bag has it
  (:func:`accel_bias_x_path`), else left out: over a long run the random walk is not small next
  to the filter's std (cruciform 4:1 at 400 Hz over 60 s: 1.8e-3 m/s^2 of walk; conditioned on the
  turn-on value the pitch looked 4-7x overconfident, on the path it is consistent). The z bias
  state also carries the z scale factor times g, so it has no single true value and is left out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System

KEYS = ("accel_bias_t0_mps2", "gyro_scale_factor", "baro_offset_pa")


def _vector(draws: Mapping[str, Any], key: str) -> np.ndarray:
    value = draws.get(key)
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"sensor_draws.{key}: expected 3 numbers, got {value!r}") from err
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"sensor_draws.{key}: expected 3 finite numbers, got {value!r}")
    return v


def draw_states(draws: Mapping[str, Any], system: System) -> dict[str, float]:
    """True values of ``gyro_scale``, ``baro_bias``, ``accel_bias_x`` (turn-on value) from a
    bag's recorded draws (sensor axes) and the system's IMU mounting. Raises ValueError naming a
    missing or malformed key and its value."""
    missing = [k for k in KEYS if k not in draws]
    if missing:
        raise ValueError(f"sensor_draws: missing {', '.join(missing)} (has {sorted(draws)})")
    r_sb = sensor_from_body(system)
    scale = _vector(draws, "gyro_scale_factor")
    bias = _vector(draws, "accel_bias_t0_mps2")
    offset = draws["baro_offset_pa"]
    if isinstance(offset, bool) or not isinstance(offset, (int, float)) or not math.isfinite(offset):
        raise ValueError(f"sensor_draws.baro_offset_pa: expected a finite number, got {offset!r}")
    return {"gyro_scale": float((r_sb.T @ np.diag(scale) @ r_sb)[1, 1]),
            "baro_bias": float(offset), "accel_bias_x": float((r_sb.T @ bias)[0])}


def accel_bias_x_path(truth: Mapping[str, np.ndarray], system: System) -> np.ndarray | None:
    """Body-x accelerometer bias at the truth stamps, m/s^2, from the sensor-axis columns
    ``imu_accel_bias_{x,y,z}`` of :func:`parachute_ros.bag.reader.read_truth`; None without them."""
    names = ("imu_accel_bias_x", "imu_accel_bias_y", "imu_accel_bias_z")
    if not all(n in truth for n in names):
        return None
    bias_s = np.column_stack([np.asarray(truth[n], dtype=float) for n in names])
    out: np.ndarray = (bias_s @ sensor_from_body(system))[:, 0]  # rows: (R_sb^T b_s)^T
    return out


def conditioning_draws(draws: Mapping[str, Any], system: System, truth: Mapping[str, np.ndarray]
                       ) -> dict[str, float | np.ndarray]:
    """What :func:`.offline.summarize` conditions on for a bag: ``gyro_scale`` and ``baro_bias``
    as constants, ``accel_bias_x`` as its path at the truth stamps when the truth has it, else
    left out (its turn-on value ignores the random walk). Raises as :func:`draw_states`."""
    out: dict[str, float | np.ndarray] = dict(draw_states(draws, system))
    path = accel_bias_x_path(truth, system)
    if path is None:
        del out["accel_bias_x"]
    else:
        out["accel_bias_x"] = path
    return out
