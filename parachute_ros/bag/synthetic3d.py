"""The 3-D parts of synthetic drop bags (make-bag with a spin, coning or wind option).

The descent is :func:`parachute_ros.core.simulation.simulate3d.simulate3d`; the IMU reads the specific force
f = a_O + omega' x r_P + omega x (omega x r_P) - g at its point r_P (body axes, a_O = v' + omega x v
the inertial acceleration of O) and the body rates, both rotated into the sensor frame as in the
planar bags. Truth: the full orientation and 3-D twist in /truth/odometry and the 3-D topics of
:data:`.topics.TRUTH_VECTORS_3D` and :data:`.topics.TRUTH_ACCEL_VECTORS_3D` (msg_docs/bags.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.core.model.kinematics import imu_point_body, quaternion_from_matrix, rpy_matrix, sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.models import quat_multiply

Array = NDArray[np.float64]


def _enu_from_store(c: dict[str, Array]) -> Array:
    """(N, 3, 3) rotation S -> ENU from the orientation columns."""
    x, y, z, w = (c[f"orientation_{k}"] for k in ("x", "y", "z", "w"))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def body_motion(c: dict[str, Array]) -> tuple[Array, Array, Array, Array]:
    """(velocity, rates, rate derivatives, inertial acceleration of O), (N, 3) each, body axes."""
    vel = np.column_stack([c["u"], c["v"], c["w"]])
    om = np.column_stack([c["p"], c["q"], c["r"]])
    om_dot = np.column_stack([c["p_dot"], c["q_dot"], c["r_dot"]])
    acc = np.column_stack([c["u_dot"], c["v_dot"], c["w_dot"]]) + np.cross(om, vel)
    return vel, om, om_dot, acc


def physical_imu3d(system: System, c: dict[str, Array]) -> tuple[Array, Array, Array]:
    """True specific force (N, 3) m/s^2 and rate (N, 3) rad/s in the sensor frame, IMU altitude (N,) m."""
    point = imu_point_body(system)
    _, om, om_dot, acc = body_motion(c)
    a_p = acc + np.cross(om_dot, point) + np.cross(om, np.cross(om, point))
    d = np.diag([1.0, -1.0, -1.0])
    r_es = _enu_from_store(c)
    # gravity direction (down) in body axes: B = D S, ENU down = (0, 0, -1): g_B = g D R_S_ENU (0, 0, -1)
    down_b = np.einsum("ij,nj->ni", d, -r_es[:, 2, :])
    f_body = a_p - system.gravity_mps2 * down_b
    r = sensor_from_body(system)
    accel = f_body @ r.T
    gyro = om @ r.T
    h_imu = c["altitude"] + np.einsum("nj,j->n", np.einsum("ij,nj->ni", d, r_es[:, 2, :]), point)
    return np.ascontiguousarray(accel), np.ascontiguousarray(gyro), h_imu


def sensor_quaternions3d(system: System, c: dict[str, Array]) -> Array:
    """(N, 4) orientation (x, y, z, w) of the IMU sensor frame in ENU."""
    q_s = np.column_stack([c[f"orientation_{k}"] for k in ("x", "y", "z", "w")])
    q_mount = np.asarray(quaternion_from_matrix(rpy_matrix(*np.radians(system.imu.mounting_rpy_deg))))
    return quat_multiply(q_s, np.tile(q_mount, (q_s.shape[0], 1)))


def odometry_tail3d(c: dict[str, Array]) -> Array:
    """Odometry fields after the header: ENU position, S orientation, twist of O in S axes."""
    n = c["t"].size
    tail = np.zeros((n, 85))
    tail[:, 0], tail[:, 1], tail[:, 2] = c["x_e"], c["north"], c["altitude"]
    for k, name in enumerate(("x", "y", "z", "w")):
        tail[:, 3 + k] = c[f"orientation_{name}"]
    tail[:, 43], tail[:, 44], tail[:, 45] = c["u"], -c["v"], -c["w"]  # S = diag(1, -1, -1) B
    tail[:, 46], tail[:, 47], tail[:, 48] = c["p"], -c["q"], -c["r"]
    return tail


def truth_vectors3d(c: dict[str, Array]) -> dict[str, Array]:
    """Values of every truth Vector3Stamped topic of a 3-D bag (planar topics with 3-D meanings)."""
    _, _, om_dot, acc = body_motion(c)
    values = dict(c, lateral_velocity=c["east_velocity"], alpha_t=c["alpha"], tilt=c["theta"])
    out = {}
    for topic, names in (*topics.TRUTH_VECTORS.items(), *topics.TRUTH_VECTORS_3D.items()):
        out[topic] = np.column_stack([values[n] if n is not None else np.zeros_like(c["t"]) for n in names])
    s = np.array([1.0, -1.0, -1.0])
    out[topics.TRUTH_ACCELERATION] = acc * s
    out[topics.TRUTH_ANGULAR_ACCELERATION] = om_dot * s
    return out
