"""Sensor kinematics on the rigid body (docs/model.md §9) and frame conventions.

Frames:

* model body axes ``B`` (FRD-like): z along the symmetry axis from canopy to store, x in the
  plane of motion, y = z cross x. theta is the tilt of z from the downward vertical, q = dtheta/dt.
* store frame ``S`` (ROS FLU, REP-103): x = B.x, y = -B.y, z = -B.z (z up along the axis when
  hanging). ``R_S_FROM_B = diag(1, -1, -1)``.
* sensor frame of the IMU: rotated from ``S`` by ``mounting_rpy_deg`` (roll, pitch, yaw about the
  fixed S axes, applied x then y then z: R_S_from_sensor = Rz(yaw) Ry(pitch) Rx(roll)).
* world ENU (REP-103/105): the plane of motion is east-up; x_E (model) = east, altitude = up. At
  theta = 0 the store frame S coincides with ENU; a tilt theta is a rotation by -theta about
  the ENU y (north) axis.

Specific force (REP-145): f = a_P - g, so an accelerometer at rest with its z axis up reads +g.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from parachute_ros.core.model.system import System

Array = NDArray[np.float64]
R_S_FROM_B = np.diag([1.0, -1.0, -1.0])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> Array:
    """Rotation matrix Rz(yaw) Ry(pitch) Rx(roll) (angles in rad)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def sensor_from_body(system: System) -> Array:
    """R such that v_sensor = R @ v_B (3x3)."""
    r_s_from_sensor = rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))
    return r_s_from_sensor.T @ R_S_FROM_B


def imu_point_body(system: System) -> Array:
    """IMU position in model body axes from the origin O (m): (x_P, y_P, z_P)."""
    x, y, z = system.imu.position_m
    return np.array([x, -y, system.z_store - z])


def point_acceleration_body(
    u: ArrayLike, w: ArrayLike, q: ArrayLike, u_dot: ArrayLike, w_dot: ArrayLike,
    q_dot: ArrayLike, point: Array,
) -> tuple[Array, Array]:
    """Inertial acceleration (a_x, a_z) of a body point ``point`` = (x_P, y_P, z_P) in B axes.

    a_P = a_O + q_dot x r + w x (w x r) with a_O = (u_dot + q w, ., w_dot - q u).
    """
    uu, ww, qq, ud, wd, qd = (np.asarray(v, dtype=float) for v in (u, w, q, u_dot, w_dot, q_dot))
    xp, zp = float(point[0]), float(point[2])
    ax = ud + qq * ww + qd * zp - qq * qq * xp
    az = wd - qq * uu - qd * xp - qq * qq * zp
    return ax, az


def specific_force_body(
    theta: ArrayLike, u: ArrayLike, w: ArrayLike, q: ArrayLike, u_dot: ArrayLike,
    w_dot: ArrayLike, q_dot: ArrayLike, point: Array, g: float,
) -> Array:
    """Specific force f = a_P - g at ``point`` in B axes, shape (3, ...) (m/s^2)."""
    th = np.asarray(theta, dtype=float)
    ax, az = point_acceleration_body(u, w, q, u_dot, w_dot, q_dot, point)
    fx = ax + g * np.sin(th)
    fz = az - g * np.cos(th)
    return np.stack([fx, np.zeros_like(fx), fz])


def gyro_body(q: ArrayLike) -> Array:
    """Angular rate in B axes, shape (3, ...) (rad/s)."""
    qq = np.asarray(q, dtype=float)
    z = np.zeros_like(qq)
    return np.stack([z, qq, z])


def to_sensor(r_sensor_from_body: Array, v_body: Array) -> Array:
    """Rotate (3, ...) body vectors into the sensor frame."""
    return np.tensordot(r_sensor_from_body, v_body, axes=1)


def store_orientation_enu(theta: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of the store frame S in ENU for tilt ``theta`` (rad)."""
    half = -0.5 * theta  # rotation by -theta about ENU y (north)
    return (0.0, math.sin(half), 0.0, math.cos(half))


def sensor_orientation_enu(system: System, theta: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of the IMU sensor frame in ENU."""
    r_enu_from_s = rpy_matrix(0.0, -theta, 0.0)
    r_s_from_sensor = rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))
    return quaternion_from_matrix(r_enu_from_s @ r_s_from_sensor)


def quaternion_from_matrix(r: Array) -> tuple[float, float, float, float]:
    """(x, y, z, w) unit quaternion of a rotation matrix (Shepperd's method)."""
    tr = float(np.trace(r))
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return (float(x), float(y), float(z), float(w))
