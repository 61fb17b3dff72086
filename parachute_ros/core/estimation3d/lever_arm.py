"""The IMU's lever arm about the point a steady phase's section turns about, from its samples.

The filter predicts the accelerometer at the IMU point r (from O, :mod:`.model`):
f = R (a_O + omega' x r + omega x (omega x r) - g_B) + b_a. The canopy-store model is one rigid
body, so it puts r at the system file's IMU position, 2.5-4.5 m from O on the FIRM sections, and
predicts the centripetal force of a rotation about O. A section tumbling on a shock cord, or
spinning and swinging under its canopy, turns about a point near itself: its accelerometer's
fast part is omega' x r_c + omega x (omega x r_c) with r_c the IMU's position from that point.

:func:`lever_arm_from_data` finds r_c (sensor axes) by linear least squares on the phase's
samples (the standard IMU lever-arm fit): f - its 2 s running mean = (M - its running mean) r_c,
with M = [omega']_x + [omega]_x^2 (omega' from the gyro by central differences); the running
means take out the slowly varying a_O - g_B (a linear filter: it commutes with the constant r_c,
a running median would bias the fit). :func:`with_lever_arm` sets the system's
IMU position so that the model's r is r_c, i.e. the model's O at that point (the barometer's
altitude follows the IMU either way: the filter starts from the pressure).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System

Array = NDArray[np.float64]
WINDOW_S = 2.0  # s, running mean that takes out a_O - g_B


@dataclass(frozen=True)
class LeverArm:
    r_sensor_m: tuple[float, float, float]  # m, the IMU from the point the section turns about, sensor axes
    explained_fraction: float  # of the accelerometer's fast variance (about its running median)


def running_mean(t: Array, x: Array, window_s: float) -> Array:
    """Mean over a centred window of about ``window_s`` (in samples of the median spacing; the
    ends padded with the edge values)."""
    k = max(1, round(0.5 * window_s / float(np.median(np.diff(t)))))
    c = np.concatenate([[0.0], np.cumsum(np.pad(x, k, mode="edge"))])
    return np.asarray((c[2 * k + 1:] - c[:-2 * k - 1]) / (2 * k + 1), dtype=float)


def _skew(w: Array) -> Array:
    z = np.zeros((w.shape[0], 3, 3))
    z[:, 0, 1], z[:, 0, 2], z[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    z[:, 1, 0], z[:, 2, 0], z[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return z


def lever_arm_from_data(t: Array, accel: Array, gyro: Array) -> LeverArm | None:
    """r_c of a phase's IMU samples (stamps ``t`` s, ``accel`` (N, 3) m/s^2, ``gyro`` (N, 3)
    rad/s, sensor axes; module docstring); None with fewer than 20 samples."""
    if t.size < 20:
        return None
    wd = np.gradient(gyro, t, axis=0)
    sw = _skew(gyro)
    m = _skew(wd) + np.einsum("nij,njk->nik", sw, sw)

    def fast(x: Array) -> Array:
        return np.asarray(x - running_mean(t, x, WINDOW_S), dtype=float)

    f = np.column_stack([fast(accel[:, i]) for i in range(3)]).reshape(-1)
    a = np.stack([np.column_stack([fast(m[:, i, j]) for j in range(3)]) for i in range(3)], axis=1).reshape(-1, 3)
    r, *_ = np.linalg.lstsq(a, f, rcond=None)
    total = float(f @ f)
    res = f - a @ r
    explained = 1.0 - float(res @ res) / total if total > 0.0 else 0.0
    return LeverArm((float(r[0]), float(r[1]), float(r[2])), explained)


def with_lever_arm(system: System, r_sensor_m: tuple[float, float, float]) -> System:
    """``system`` with its IMU position set so that the model's IMU point from O
    (:func:`..kinematics.imu_point_body`, body axes) is ``r_sensor_m`` (sensor axes, m) rotated by
    the system's mounting."""
    r_b = sensor_from_body(system).T @ np.asarray(r_sensor_m, dtype=float)
    pos = (float(r_b[0]), float(-r_b[1]), float(system.z_store - r_b[2]))  # inverse of imu_point_body
    return dataclasses.replace(system, imu=dataclasses.replace(system.imu, position_m=pos))
