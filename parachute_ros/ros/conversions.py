"""Messages <-> core types. No physics: field mapping, frame sign flips and validation only.

Inputs (``sensor_msgs/Imu``, ``sensor_msgs/FluidPressure``) become :class:`ImuSample` /
:class:`BaroSample` exactly as :func:`parachute_ros.bag.reader.read_samples` builds them from a bag
(``t = (sec * 1e9 + nanosec) * 1e-9``; orientation ``None`` when ``orientation_covariance[0] ==
-1``; a pressure variance of 0 is "unknown"), so the live node and the offline ``estimate`` feed
the filter identical samples. A message that cannot be converted raises :class:`MessageRejectedError` with
the counted reason: ``zero_stamp`` (unstamped), ``stamp_nanosec_out_of_range`` (``nanosec`` not
below 1e9: not a valid ``builtin_interfaces/Time``), ``accel_not_provided`` / ``gyro_not_provided``
(``covariance[0] == -1`` on those fields), ``bad_variance`` (negative or non-finite pressure
variance). Non-finite values and absurd magnitudes are left to the estimator, which counts them.

Outputs: :func:`odometry` and its pose as a transform (:func:`transform`, for ``/tf``); the typed
``DescentEstimate`` is built in :mod:`.estimate_message`. Frame conventions (REP-103/105, msg_docs/topics.md): the
Odometry pose is the model origin O in the ENU world frame (``odom``) (x east = the model's x_E, z up =
altitude above MSL); the child frame (``base_link``) has the axes of the store frame S (FLU: x = body x,
y = -body y, z = -body z, up along the axis when hanging). Hence the pose orientation is a
rotation by -theta about ENU y, the twist (in the child frame) is (u, 0, -w) and (0, -q, 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry

from parachute_ros.core.estimation import Estimate
from parachute_ros.core.estimation3d.spatial_estimate import SpatialEstimate
from parachute_ros.core.model.kinematics import store_orientation_enu
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

UNOBSERVED_VARIANCE = 1.0e6  # variance written for components the planar filter does not estimate
# pose covariance rows (x, y, z, rot_x, rot_y, rot_z) and twist rows (vx, vy, vz, wx, wy, wz):
# which estimate state (index into Estimate.covariance over altitude, theta, u, w, q) and sign
POSE_MAP = {2: (0, 1.0), 4: (1, -1.0)}  # z = altitude, rot_y = -theta
TWIST_MAP = {0: (2, 1.0), 2: (3, -1.0), 4: (4, -1.0)}  # vx = u, vz = -w, wy = -q


class MessageRejectedError(Exception):
    """The message cannot become a sample; ``reason`` is the counted key."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def stamp_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_s(stamp: Time) -> float:
    """Seconds as the bag reader computes them (integer ns times 1e-9)."""
    return stamp_ns(stamp) * 1e-9


def time_msg(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _stamp(msg: object) -> float:
    st = msg.header.stamp  # type: ignore[attr-defined]
    if not 0 <= int(st.nanosec) < 1_000_000_000:  # not a normalised builtin_interfaces/Time
        raise MessageRejectedError("stamp_nanosec_out_of_range")
    if st.sec == 0 and st.nanosec == 0:
        raise MessageRejectedError("zero_stamp")
    return stamp_s(st)


def _tuple(values: Sequence[float]) -> tuple[float, ...]:
    if isinstance(values, np.ndarray):  # rclpy's float64[9] fields: tolist() gives Python floats
        return tuple(values.astype(float, copy=False).tolist())
    return tuple(float(v) for v in values)


def imu_sample(msg: object) -> ImuSample:
    """``sensor_msgs/Imu`` (rclpy or rosbags message) -> :class:`ImuSample`."""
    t = _stamp(msg)
    m = msg  # duck-typed: same field names in rclpy and rosbags messages
    acc_cov = _tuple(m.linear_acceleration_covariance)  # type: ignore[attr-defined]
    gyr_cov = _tuple(m.angular_velocity_covariance)  # type: ignore[attr-defined]
    ori_cov = _tuple(m.orientation_covariance)  # type: ignore[attr-defined]
    if acc_cov and acc_cov[0] == -1.0:
        raise MessageRejectedError("accel_not_provided")
    if gyr_cov and gyr_cov[0] == -1.0:
        raise MessageRejectedError("gyro_not_provided")
    a, w, o = m.linear_acceleration, m.angular_velocity, m.orientation  # type: ignore[attr-defined]
    has_ori = ori_cov[0] != -1.0
    return ImuSample(
        t=t, accel=(float(a.x), float(a.y), float(a.z)), gyro=(float(w.x), float(w.y), float(w.z)),
        accel_cov=acc_cov, gyro_cov=gyr_cov,
        orientation=(float(o.x), float(o.y), float(o.z), float(o.w)) if has_ori else None,
        orientation_cov=ori_cov if has_ori else None,
        frame_id=str(m.header.frame_id))  # type: ignore[attr-defined]


def baro_sample(msg: object) -> BaroSample:
    """``sensor_msgs/FluidPressure`` (Pa) -> :class:`BaroSample` (variance 0: unknown)."""
    t = _stamp(msg)
    p = float(msg.fluid_pressure)  # type: ignore[attr-defined]
    v = float(msg.variance)  # type: ignore[attr-defined]
    if not math.isfinite(v) or v < 0.0:
        raise MessageRejectedError("bad_variance")
    return BaroSample(t=t, pressure_pa=p, variance_pa2=v if v > 0.0 else None,
                      frame_id=str(msg.header.frame_id))  # type: ignore[attr-defined]


def estimate_is_finite(e: Estimate | SpatialEstimate) -> bool:
    """Every value, standard deviation and covariance entry finite (a sum propagates inf and NaN;
    a finite sum beyond the float range, an absurd estimate, is refused as well)."""
    total = e.t + sum(e.row().values()) + sum(e.covariance)
    return math.isfinite(total)


def _covariance_index(mapping: dict[int, tuple[int, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(entries of the 6x6 row-major message covariance, entries of the 5x5 estimate covariance,
    signs) of ``mapping``."""
    rows, sources, signs = [], [], []
    for row, (si, sign_i) in mapping.items():
        for col, (sj, sign_j) in mapping.items():
            rows.append(row * 6 + col)
            sources.append(si * 5 + sj)
            signs.append(sign_i * sign_j)
    return np.array(rows), np.array(sources), np.array(signs, dtype=float)


_POSE_INDEX = _covariance_index(POSE_MAP)
_TWIST_INDEX = _covariance_index(TWIST_MAP)
_UNOBSERVED = np.diag(np.full(6, UNOBSERVED_VARIANCE)).ravel()


def _covariance(e: Estimate, mapping: dict[int, tuple[int, float]]) -> np.ndarray:
    rows, sources, signs = _POSE_INDEX if mapping is POSE_MAP else _TWIST_INDEX if mapping is TWIST_MAP \
        else _covariance_index(mapping)
    cov = _UNOBSERVED.copy()
    cov[rows] = signs * np.asarray(e.covariance, dtype=float)[sources]
    return cov


def odometry(e: Estimate, stamp: Time, *, world_frame: str, child_frame: str,
             msg: Odometry | None = None) -> Odometry:
    """``nav_msgs/Odometry`` of an estimate (layout in the module docstring). ``msg``: a message
    to fill in place of a new one (the node reuses one: publishing copies it)."""
    msg = Odometry() if msg is None else msg
    msg.header.stamp = stamp
    msg.header.frame_id = world_frame
    msg.child_frame_id = child_frame
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = 0.0, 0.0, float(e.altitude)
    qx, qy, qz, qw = store_orientation_enu(float(e.theta))
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = qx, qy, qz, qw
    msg.pose.covariance = _covariance(e, POSE_MAP)
    tw = msg.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = float(e.u), 0.0, -float(e.w)
    tw.angular.x, tw.angular.y, tw.angular.z = 0.0, -float(e.q), 0.0
    msg.twist.covariance = _covariance(e, TWIST_MAP)
    return msg


def spatial_odometry(e: SpatialEstimate, stamp: Time, *, world_frame: str, child_frame: str,
                     msg: Odometry | None = None) -> Odometry:
    """``nav_msgs/Odometry`` of a 3-D filter estimate: the pose (altitude, the store frame's
    orientation) and twist (air-relative velocity and rates in the child frame) with the
    covariances the core computed (:mod:`..core.estimation3d.spatial_estimate`)."""
    msg = Odometry() if msg is None else msg
    msg.header.stamp = stamp
    msg.header.frame_id = world_frame
    msg.child_frame_id = child_frame
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = 0.0, 0.0, float(e.values["altitude"])
    o = pose.orientation
    o.x, o.y, o.z, o.w = e.orientation
    msg.pose.covariance = np.asarray(e.pose_covariance, dtype=float)
    v = e.values
    tw = msg.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = float(v["u"]), -float(v["v"]), -float(v["w"])
    tw.angular.x, tw.angular.y, tw.angular.z = float(v["p"]), -float(v["q"]), -float(v["r"])
    msg.twist.covariance = np.asarray(e.twist_covariance, dtype=float)
    return msg


def transform(odom: Odometry) -> TransformStamped:
    """The ``header.frame_id -> child_frame_id`` transform of an odometry message: its pose."""
    tf = TransformStamped()
    tf.header.stamp = odom.header.stamp
    tf.header.frame_id = odom.header.frame_id
    tf.child_frame_id = odom.child_frame_id
    pos, ori = odom.pose.pose.position, odom.pose.pose.orientation
    tr, rot = tf.transform.translation, tf.transform.rotation
    tr.x, tr.y, tr.z = pos.x, pos.y, pos.z
    rot.x, rot.y, rot.z, rot.w = ori.x, ori.y, ori.z, ori.w
    return tf


# estimator output topic (relative name, remappable)
ODOMETRY_TOPIC = "estimate/odometry"
